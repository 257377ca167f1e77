use super::*;
use crate::io::ParquetSource;
use hh4b_framework::arrow::array::{Array, RecordBatch};
use hh4b_framework::arrow::compute::{cast, concat_batches};
use hh4b_framework::harness::{configure, refused};

/// A fixture of hh4b-rootio (written by rootio/scripts/make_fixtures.py).
pub(crate) fn fixture(name: &str) -> String {
    format!("{}/../rootio/tests/data/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// Every batch of a source of at most `step` events, put together.
pub(crate) fn drain(source: &mut dyn Source, step: usize) -> RecordBatch {
    let mut batches = Vec::new();
    while let Some(b) = source.next_batch(step).unwrap() {
        assert!(b.rows() <= step);
        batches.push(b.materialize().unwrap());
    }
    concat_batches(&source.schema(), &batches).unwrap()
}

fn root(params: &str) -> Result<RootSource, Vec<String>> {
    configure::<RootSource>(params)
}

/// Checks that each column of `expected` is in `got` with the same values.
fn assert_same_columns(got: &RecordBatch, expected: &RecordBatch) {
    assert_eq!(got.num_rows(), expected.num_rows());
    for (field, column) in expected.schema().fields().iter().zip(expected.columns()) {
        let mine = got.column_by_name(field.name()).unwrap();
        // The Parquet list items are named "element" and nullable: compare values only.
        let theirs = cast(column, mine.data_type()).unwrap();
        assert_eq!(mine.to_data(), theirs.to_data(), "column {}", field.name());
    }
}

#[test]
fn both_root_layouts_stream_the_values_of_the_parquet_file() {
    let mut parquet: ParquetSource =
        configure(&format!("files = ['{}']", fixture("ntuple.parquet"))).unwrap();
    let expected = drain(&mut parquet, 1000);
    for file in ["ntuple_uproot.root", "ntuple_vector.root"] {
        let mut s = root(&format!("files = ['{}']", fixture(file))).unwrap();
        assert_eq!(s.total_events(), Some(300));
        assert_same_columns(&drain(&mut s, 64), &expected);
    }
}

#[test]
fn several_files_in_order_with_a_projection() {
    let params = format!(
        "files = ['{}', '{}']\ncolumns = ['jet_pt', 'HT', 'part_pid']",
        fixture("ntuple_uproot.root"),
        fixture("ntuple_vector.root")
    );
    let mut s = root(&params).unwrap();
    assert_eq!(s.total_events(), Some(600));
    assert!(
        s.origin().ends_with("ntuple_uproot.root and 1 more files"),
        "{}",
        s.origin()
    );
    let names: Vec<String> = s
        .schema()
        .fields()
        .iter()
        .map(|f| f.name().clone())
        .collect();
    assert_eq!(names, ["HT", "part_pid", "jet_pt"], "the tree's order");
    let all = drain(&mut s, 128);
    assert_eq!(all.slice(0, 300).columns(), all.slice(300, 300).columns());
}

/// Each batch says where its events are: the file and the entry of its first event, so an
/// error on one event names both; each file is one part (the unit of `--shard`).
#[test]
fn batches_name_their_file_and_entries_and_files_are_the_parts() {
    let (a, b) = (fixture("ntuple_uproot.root"), fixture("ntuple_vector.root"));
    let mut s = root(&format!("files = ['{a}', '{b}']\ncolumns = ['HT']")).unwrap();
    assert_eq!(s.parts(), Some(vec![300, 300]));
    let mut seen = Vec::new();
    while let Some(p) = s.next_batch(128).unwrap() {
        seen.push((p.part(), p.origin().unwrap().describe(1)));
    }
    let expected: Vec<(usize, String)> =
        [(0, a.as_str(), 1), (0, &a, 129), (0, &a, 257), (1, &b, 1)]
            .into_iter()
            .map(|(part, file, row)| (part, format!("row {row} of {file}")))
            .collect();
    assert_eq!(seen[..4], expected[..]);
    let mut second = root(&format!("files = ['{a}', '{b}']\ncolumns = ['HT']")).unwrap();
    second.keep_parts(1..2).unwrap();
    assert_eq!(second.total_events(), Some(300));
}

#[test]
fn missing_trees_branches_and_files_are_named() {
    let e = refused::<RootSource>(&format!(
        "files = ['{}']\ntree = 'Events'",
        fixture("ntuple_uproot.root")
    ));
    assert!(
        e[0].contains("ntuple_uproot.root: no tree 'Events' (its trees: tree)"),
        "{e:?}"
    );
    let e = refused::<RootSource>(&format!(
        "files = ['{}']\ncolumns = ['part_ptt']",
        fixture("ntuple_uproot.root")
    ));
    assert!(
        e[0].ends_with("tree 'tree' has no branch 'part_ptt' (did you mean 'part_pt'?)"),
        "{e:?}"
    );
    // The vector file has no counter branches: a second file must have the first one's.
    let both = format!(
        "files = ['{}', '{}']",
        fixture("ntuple_uproot.root"),
        fixture("ntuple_vector.root")
    );
    let e = refused::<RootSource>(&both);
    assert!(e[0].contains("has no branch 'npart'"), "{e:?}");
    let e = refused::<RootSource>("files = ['no/such/file.root']");
    assert!(e[0].contains("no/such/file.root: cannot open"), "{e:?}");
}
