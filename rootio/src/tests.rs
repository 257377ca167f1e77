//! Tests on the committed fixtures (`tests/data`, written by `scripts/make_fixtures.py`).

use crate::{RootError, RootTree};
use arrow::array::{Array, AsArray, RecordBatch};
use arrow::compute::concat_batches;
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn parquet(name: &str) -> RecordBatch {
    let file = std::fs::File::open(data(name)).unwrap();
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap();
    let batches: Vec<RecordBatch> = reader.map(Result::unwrap).collect();
    concat_batches(&batches[0].schema(), &batches).unwrap()
}

/// All readable branches, read in batches of `step` entries and put together.
fn read_all(tree: &RootTree, step: usize) -> RecordBatch {
    let columns = tree.readable();
    let n = tree.entries() as usize;
    let batches: Vec<RecordBatch> = (0..n)
        .step_by(step)
        .map(|start| {
            tree.read(&columns, start as u64, step.min(n - start))
                .unwrap()
        })
        .collect();
    concat_batches(&tree.schema(&columns).unwrap(), &batches).unwrap()
}

/// Same values, whatever the name and nullability of a list's item field.
fn same_values(a: &dyn Array, b: &dyn Array) -> bool {
    match (a.as_list_opt::<i32>(), b.as_list_opt::<i32>()) {
        (Some(x), Some(y)) => x.offsets() == y.offsets() && same_values(x.values(), y.values()),
        (None, None) => a.to_data() == b.to_data(),
        _ => false,
    }
}

fn assert_matches_parquet(root: &str, step: usize) {
    let tree = RootTree::open(data(root), "tree").unwrap();
    let expected = parquet("ntuple.parquet");
    assert_eq!(tree.entries(), expected.num_rows() as u64);
    let got = read_all(&tree, step);
    for (field, column) in expected.schema().fields().iter().zip(expected.columns()) {
        let mine = got
            .column_by_name(field.name())
            .unwrap_or_else(|| panic!("{root}: no column {}", field.name()));
        assert!(
            same_values(mine, column),
            "{root}: column {} differs",
            field.name()
        );
    }
}

#[test]
fn uproot_counted_arrays_give_exactly_the_parquet_values() {
    assert_matches_parquet("ntuple_uproot.root", 64);
    let tree = RootTree::open(data("ntuple_uproot.root"), "tree").unwrap();
    let b = &tree.branches()[tree.branch_index("part_px").unwrap()];
    assert_eq!(b.type_name, "float[]");
    assert!(
        tree.branch_index("npart").is_some(),
        "uproot's counter branch"
    );
}

#[test]
fn std_vector_branches_give_exactly_the_parquet_values() {
    assert_matches_parquet("ntuple_vector.root", 100);
    let tree = RootTree::open(data("ntuple_vector.root"), "tree").unwrap();
    let b = &tree.branches()[tree.branch_index("jet_pt").unwrap()];
    assert!(b.type_name.contains("vector<float>"), "{}", b.type_name);
}

#[test]
fn every_codec_gives_the_same_values_across_basket_boundaries() {
    let reference = read_all(
        &RootTree::open(data("codec_zlib.root"), "tree").unwrap(),
        500,
    );
    let x = reference
        .column_by_name("x")
        .unwrap()
        .as_primitive::<arrow::datatypes::Float32Type>();
    assert_eq!(x.value(7), 3.5);
    let v = reference.column_by_name("v").unwrap().as_list::<i32>();
    assert_eq!(v.value_length(13), 13 % 7);
    for codec in ["lz4", "lzma", "zstd"] {
        let tree = RootTree::open(data(&format!("codec_{codec}.root")), "tree").unwrap();
        // Baskets hold 200 entries: batches of 150 start and end inside them.
        let got = read_all(&tree, 150);
        for name in ["x", "i", "v", "w"] {
            let (a, b) = (
                got.column_by_name(name).unwrap(),
                reference.column_by_name(name).unwrap(),
            );
            assert!(same_values(a, b), "{codec}: {name} differs");
        }
    }
}

fn message(e: RootError) -> String {
    e.to_string()
}

#[test]
fn a_missing_tree_or_branch_is_named() {
    let e = message(RootTree::open(data("codec_zlib.root"), "events").unwrap_err());
    assert!(
        e.contains("codec_zlib.root: no tree 'events' (its trees: tree)"),
        "{e}"
    );
    let tree = RootTree::open(data("codec_zlib.root"), "tree").unwrap();
    assert_eq!(tree.branch_index("y"), None);
    let e = message(tree.no_branch("y", String::new()));
    assert!(
        e.ends_with("codec_zlib.root: tree 'tree' has no branch 'y'"),
        "{e}"
    );
}

/// A copy of a fixture in the temporary directory, changed by `edit`.
fn edited(name: &str, tag: &str, edit: impl FnOnce(&mut Vec<u8>)) -> PathBuf {
    let mut bytes = std::fs::read(data(name)).unwrap();
    edit(&mut bytes);
    let path =
        std::env::temp_dir().join(format!("hh4b-rootio-{}-{tag}-{name}", std::process::id()));
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn a_truncated_file_is_an_error_not_a_panic() {
    for keep in [10, 2000, 20000] {
        let path = edited("codec_zlib.root", &format!("cut{keep}"), |b| {
            b.truncate(keep)
        });
        let e = message(RootTree::open(&path, "tree").unwrap_err());
        assert!(
            e.contains(&path.display().to_string()) && e.contains("truncated"),
            "{e}"
        );
        std::fs::remove_file(path).unwrap();
    }
}

#[test]
fn an_unsupported_codec_names_file_and_branch() {
    let tree = RootTree::open(data("codec_zlib.root"), "tree").unwrap();
    let i = tree.branch_index("v").unwrap();
    let basket = &tree.branches()[i].baskets[1].record;
    let at = (basket.seek + i64::from(basket.keylen)) as usize;
    let path = edited("codec_zlib.root", "cs", |b| {
        assert_eq!(&b[at..at + 2], b"ZL");
        b[at..at + 2].copy_from_slice(b"CS");
    });
    let tree = RootTree::open(&path, "tree").unwrap();
    assert!(
        tree.read(&[i], 0, 200).is_ok(),
        "the first basket is intact"
    );
    let e = message(tree.read(&[i], 150, 100).unwrap_err());
    assert!(
        e.contains(&format!("{}: branch 'v': basket at byte", path.display()))
            && e.contains("old ROOT (CS) block: this compression is not supported"),
        "{e}"
    );
    std::fs::remove_file(path).unwrap();
}

#[test]
fn batches_end_at_cluster_boundaries_in_reach() {
    let tree = RootTree::open(data("codec_zstd.root"), "tree").unwrap();
    let all = tree.readable();
    assert_eq!(tree.batch_end(&all, 0, 150), 150, "no boundary in reach");
    assert_eq!(tree.batch_end(&all, 0, 450), 400);
    assert_eq!(tree.batch_end(&all, 150, 1000), 500, "the end of the tree");
}
