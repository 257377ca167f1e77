"""The pyarrow side of the skim benchmark: stream a Parquet file batch by batch, keep events
with pfcand_sum_HT >= 400 GeV, write the same columns with zstd (level 3), as configs in
benches/skim_bench.toml do with hh4b.

usage: skim_pyarrow.py INPUT OUTPUT THREADS BATCH_SIZE
"""

import sys
import time

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq


def main() -> None:
    src, dst, threads, batch_size = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    pa.set_cpu_count(threads)
    pa.set_io_thread_count(threads)
    start = time.perf_counter()
    reader = pq.ParquetFile(src)
    columns = [n for n in reader.schema_arrow.names if n.startswith("part_") or n.startswith("pfcand_sum_") or n == "event"]
    writer = None
    events = kept = 0
    for batch in reader.iter_batches(batch_size=batch_size, columns=columns, use_threads=threads > 1):
        events += batch.num_rows
        selected = batch.filter(pc.greater_equal(batch.column("pfcand_sum_HT"), 400.0))
        kept += selected.num_rows
        if writer is None:
            writer = pq.ParquetWriter(dst, batch.schema, compression="zstd", compression_level=3)
        writer.write_batch(selected, row_group_size=8192)
    if writer is not None:
        writer.close()
    seconds = time.perf_counter() - start
    print(f"pyarrow: {events} events, kept {kept}, {seconds:.3f} s, {events / seconds:.0f} events/s")


if __name__ == "__main__":
    main()
