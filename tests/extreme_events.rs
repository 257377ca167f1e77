//! Events far outside what the modules were tuned for go through the whole chain (AK4 and AK8
//! clustering with grooming, b-tagging, trigger, ParT ensemble, mass fit, the resolved and
//! boosted baselines) without an error or a panic: one event of 20 000 particles, one with
//! hundreds of jets, one without particles, beside an ordinary event.

mod common;

use common::{hh4b, text};
use hh4b_framework::arrow::array::{
    Array, ArrayRef, AsArray, Float32Array, ListArray, RecordBatch, UInt32Array,
};
use hh4b_framework::arrow::buffer::OffsetBuffer;
use hh4b_framework::arrow::compute::take;
use hh4b_framework::arrow::datatypes::{DataType, Field, Schema};
use std::path::Path;
use std::sync::Arc;

/// Particles in the crowded event.
const CROWDED: usize = 20_000;

/// Particles of the many-jets event: one hard particle on every cell of a 0.5 × 0.5 grid in
/// (η, φ) over |η| < 4.75, each of them a jet of pT 60 GeV.
fn grid() -> Vec<[f32; 4]> {
    let mut p = Vec::new();
    for i in 0..20 {
        let eta = -4.75 + 0.5 * i as f32;
        for j in 0..12 {
            let phi = -3.0 + 0.5 * j as f32;
            let pt = 60.0f32;
            let (px, py, pz) = (pt * phi.cos(), pt * phi.sin(), pt * eta.sinh());
            p.push([px, py, pz, (px * px + py * py + pz * pz).sqrt()]);
        }
    }
    p
}

/// Which source particle each output particle copies, per output event, and the kinematics
/// that replace the copy's (None: keep them).
struct Plan {
    rows: Vec<usize>,
    particles: Vec<Vec<usize>>,
    kinematics: Vec<Option<Vec<[f32; 4]>>>,
}

/// Event 0 tiled to 20 000 particles (each copy turned in φ, so they do not coincide), the
/// grid event, an event without particles, and the toy's event 1 unchanged.
fn plan(n0: usize, n1: usize, px: &[f32], py: &[f32], pz: &[f32], e: &[f32]) -> Plan {
    let crowded: Vec<usize> = (0..CROWDED).map(|k| k % n0).collect();
    let turned: Vec<[f32; 4]> = (0..CROWDED)
        .map(|k| {
            let (i, copy) = (k % n0, (k / n0) as f32);
            let (s, c) = (0.013 * copy).sin_cos();
            [c * px[i] - s * py[i], s * px[i] + c * py[i], pz[i], e[i]]
        })
        .collect();
    let grid = grid();
    Plan {
        rows: vec![0, 0, 0, 1],
        particles: vec![
            crowded,
            (0..grid.len()).map(|k| k % n0).collect(),
            Vec::new(),
            (n0..n0 + n1).collect(),
        ],
        kinematics: vec![Some(turned), Some(grid), None, None],
    }
}

/// `batch` (two toy events) rewritten by `plan`: particle lists gathered particle by particle,
/// the four-vector columns replaced where the plan says, other columns taken by row.
fn rewrite(batch: &RecordBatch) -> RecordBatch {
    let list = |name: &str| batch.column_by_name(name).unwrap().as_list::<i32>().clone();
    let f32s = |name: &str| {
        list(name)
            .values()
            .as_primitive::<hh4b_framework::arrow::datatypes::Float32Type>()
            .values()
            .to_vec()
    };
    let counts = list("part_px");
    let (n0, n1) = (
        counts.value_length(0) as usize,
        counts.value_length(1) as usize,
    );
    let four = ["part_px", "part_py", "part_pz", "part_energy"].map(f32s);
    let plan = plan(n0, n1, &four[0], &four[1], &four[2], &four[3]);
    let rows = UInt32Array::from(plan.rows.iter().map(|&r| r as u32).collect::<Vec<_>>());
    let mut columns: Vec<ArrayRef> = Vec::new();
    let mut fields = Vec::new();
    for (field, column) in batch.schema().fields().iter().zip(batch.columns()) {
        let new: ArrayRef = match column.data_type() {
            // Per-particle lists (the particle axis of part_px); other lists go by row.
            DataType::List(item)
                if column.as_list::<i32>().value_length(0) as usize == n0
                    && column.as_list::<i32>().value_length(1) as usize == n1 =>
            {
                let values = column.as_list::<i32>().values();
                let index: Vec<u32> = plan.particles.iter().flatten().map(|&i| i as u32).collect();
                let component = ["part_px", "part_py", "part_pz", "part_energy"]
                    .iter()
                    .position(|n| n == field.name());
                let gathered = match component {
                    Some(c) => Arc::new(Float32Array::from(
                        plan.particles
                            .iter()
                            .zip(&plan.kinematics)
                            .flat_map(|(idx, kin)| match kin {
                                Some(k) => k.iter().map(|p| p[c]).collect::<Vec<_>>(),
                                None => idx.iter().map(|&i| four[c][i]).collect(),
                            })
                            .collect::<Vec<f32>>(),
                    )) as ArrayRef,
                    None => take(values.as_ref(), &UInt32Array::from(index), None).unwrap(),
                };
                let offsets = OffsetBuffer::from_lengths(plan.particles.iter().map(Vec::len));
                Arc::new(ListArray::new(item.clone(), offsets, gathered, None))
            }
            _ => take(column.as_ref(), &rows, None).unwrap(),
        };
        fields.push(Field::new(field.name(), new.data_type().clone(), true));
        columns.push(new);
    }
    RecordBatch::try_new(Arc::new(Schema::new(fields)), columns).unwrap()
}

/// Two toy hh4b events, rewritten into the four extreme ones, as `dir/extreme.parquet`.
fn extreme_events(dir: &Path) -> std::path::PathBuf {
    let toy = dir.join("toy.parquet");
    let o = hh4b(&[
        "generate",
        "--process",
        "hh4b",
        "-n",
        "2",
        "-o",
        toy.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let file = std::fs::File::open(&toy).unwrap();
    let reader =
        parquet::arrow::arrow_reader::ParquetRecordBatchReader::try_new(file, 1024).unwrap();
    let batches: Vec<RecordBatch> = reader.map(Result::unwrap).collect();
    let batch =
        hh4b_framework::arrow::compute::concat_batches(&batches[0].schema(), &batches).unwrap();
    let extreme = rewrite(&batch);
    let path = dir.join("extreme.parquet");
    let mut writer = parquet::arrow::ArrowWriter::try_new(
        std::fs::File::create(&path).unwrap(),
        extreme.schema(),
        None,
    )
    .unwrap();
    writer.write(&extreme).unwrap();
    writer.close().unwrap();
    path
}

#[test]
fn crowded_jet_rich_and_empty_events_go_through_every_module() {
    let dir = tempfile::tempdir().unwrap();
    let input = extreme_events(dir.path());
    let root = env!("CARGO_MANIFEST_DIR");
    let config = dir.path().join("extreme.toml");
    std::fs::write(
        &config,
        format!(
            "[process]\nname = 'extreme'\non_error = 'fail'\nbatch_size = 2\n\
             [source]\ntype = 'ParquetSource'\nfiles = ['{input}']\n\
             [modules.ak4]\ntype = 'AntiKt'\nradius = 0.4\npt_min = 15.0\n\
             [modules.ak8]\ntype = 'AntiKt'\nradius = 0.8\npt_min = 150.0\n\
             soft_drop = {{ beta = 0.0, z_cut = 0.1, r0 = 0.8 }}\n\
             trimming = {{ r_sub = 0.2, pt_fraction = 0.03 }}\n\
             [modules.n4]\ntype = 'Multiplicity'\ncolumn = 'ak4.pt'\n\
             [modules.n8]\ntype = 'Multiplicity'\ncolumn = 'ak8.pt'\n\
             [modules.four_jet]\ntype = 'FourJet'\njets = 'ak4'\n\
             [modules.sophon]\ntype = 'SophonAK4'\njets = 'ak4'\nmodel = '{root}/models/btag_toy.onnx'\n\
             [modules.three_b]\ntype = 'BTagCount'\njets = 'ak4'\nscore = 'sophon.prob_b'\n\
             n_leading = 4\nmin_count = 1\nscore_min = 0.0243\n\
             [modules.features]\ntype = 'EventFeatures'\n\
             [modules.part]\ntype = 'ParTClassifier'\n\
             models = ['{root}/models/part_toy_seed1.onnx', '{root}/models/part_toy_seed2.onnx']\n\
             data_config = '{root}/models/part_toy_data_config.yaml'\nfeatures = 'features'\n\
             [modules.fit]\ntype = 'MassFit'\nscores = 'part.scores'\n\
             [modules.pairing]\ntype = 'ResolvedPairing'\njets = 'ak4'\nscore = 'sophon.prob_b'\n\
             [modules.boosted]\ntype = 'BoostedSelection'\nfatjets = 'ak8'\njets = 'ak4'\n\
             score = 'sophon.prob_b'\n\
             [modules.ntuple]\ntype = 'ParquetOutput'\nfile = 'extreme.parquet'\n\
             columns = ['event', 'n4.n', 'n8.n', 'part.d', 'fit.*', 'pairing.*', 'boosted.*']\n\
             [paths]\nall = ['ak4', 'ak8', 'n4', 'n8', 'sophon', 'three_b', 'features', 'part', 'fit', \
             'pairing', 'boosted']\n\
             [endpaths]\nout = ['ntuple']\n",
            input = input.display()
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = hh4b(&[
        "run",
        config.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(!t.contains("panicked"), "{t}");
    let file = std::fs::File::open(out.join("extreme.parquet")).unwrap();
    let written: Vec<RecordBatch> =
        parquet::arrow::arrow_reader::ParquetRecordBatchReader::try_new(file, 64)
            .unwrap()
            .map(Result::unwrap)
            .collect();
    let written =
        hh4b_framework::arrow::compute::concat_batches(&written[0].schema(), &written).unwrap();
    assert_eq!(written.num_rows(), 4, "every event written");
    let jets = hh4b_framework::arrow::compute::cast(
        written.column_by_name("n4.n").unwrap(),
        &DataType::Int64,
    )
    .unwrap();
    let jets = jets.as_primitive::<hh4b_framework::arrow::datatypes::Int64Type>();
    assert_eq!(jets.value(1), 240, "one AK4 jet per grid particle");
    assert_eq!(jets.value(2), 0, "the empty event has no jets");
    assert!(jets.value(0) > 0);
}
