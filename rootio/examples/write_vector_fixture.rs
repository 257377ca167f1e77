//! Writes the `std::vector` fixture: the events of a Parquet file as a ROOT tree `tree` whose
//! list columns are `std::vector<float>` / `std::vector<int>` branches (as C++ ntuplers such
//! as the paper's write them) and whose scalar columns are plain branches. Written with
//! oxyroot's writer, without ROOT itself; `make_fixtures.py` runs it.
//!
//!     cargo run -p hh4b-rootio --example write_vector_fixture -- IN.parquet OUT.root

use arrow::array::{Array, AsArray, RecordBatch};
use arrow::datatypes::{DataType, Float32Type, Int32Type, Int64Type};
use oxyroot::{RootFile, WriterTree};
use std::error::Error;

/// The column's values, one per event (`Vec` of the event's values for a list column).
fn values<T: arrow::datatypes::ArrowPrimitiveType>(a: &dyn Array) -> Vec<T::Native> {
    a.as_primitive::<T>().values().to_vec()
}

fn lists<T: arrow::datatypes::ArrowPrimitiveType>(a: &dyn Array) -> Vec<Vec<T::Native>> {
    let list = a.as_list::<i32>();
    (0..list.len())
        .map(|i| values::<T>(list.value(i).as_ref()))
        .collect()
}

fn add_branch(tree: &mut WriterTree, name: &str, a: &dyn Array) -> Result<(), Box<dyn Error>> {
    match a.data_type() {
        DataType::Float32 => tree.new_branch(name, values::<Float32Type>(a).into_iter()),
        DataType::Int32 => tree.new_branch(name, values::<Int32Type>(a).into_iter()),
        DataType::Int64 => tree.new_branch(name, values::<Int64Type>(a).into_iter()),
        DataType::Boolean => {
            let b = a.as_boolean();
            tree.new_branch(
                name,
                (0..b.len())
                    .map(|i| b.value(i))
                    .collect::<Vec<_>>()
                    .into_iter(),
            )
        }
        DataType::List(item) => match item.data_type() {
            DataType::Float32 => tree.new_branch(name, lists::<Float32Type>(a).into_iter()),
            DataType::Int32 => tree.new_branch(name, lists::<Int32Type>(a).into_iter()),
            other => return Err(format!("{name}: list of {other} not written").into()),
        },
        other => return Err(format!("{name}: {other} not written").into()),
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [input, output] = args.as_slice() else {
        return Err("usage: write_vector_fixture IN.parquet OUT.root".into());
    };
    let file = std::fs::File::open(input)?;
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)?
        .with_batch_size(1 << 20)
        .build()?;
    let batches = reader.collect::<Result<Vec<RecordBatch>, _>>()?;
    let batch = arrow::compute::concat_batches(&batches[0].schema(), &batches)?;
    let mut tree = WriterTree::new("tree");
    for (field, column) in batch.schema().fields().iter().zip(batch.columns()) {
        add_branch(&mut tree, field.name(), column.as_ref())?;
    }
    let mut out = RootFile::create(output)?;
    tree.write(&mut out)?;
    out.close()?;
    Ok(())
}
