//! Tests on the committed fixtures (`tests/data`, written by `scripts/make_fixtures.py`).

use crate::{RootError, RootTree};
use arrow::array::{Array, AsArray, ListArray, RecordBatch};
use arrow::compute::concat_batches;
use arrow::datatypes::Float64Type;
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
fn a_files_trees_are_listed_once_each() {
    assert_eq!(
        crate::tree_names(data("codec_zlib.root")).unwrap(),
        ["tree"]
    );
    assert_eq!(crate::tree_names(delphes()).unwrap(), ["Delphes"]);
    let e = message(crate::tree_names(data("no_such.root")).unwrap_err());
    assert!(e.contains("no_such.root: cannot open"), "{e}");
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

/// The Delphes example in `../shared` (a C++-ROOT-written file with split `TClonesArray`s).
fn delphes() -> PathBuf {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/delphes/events_delphes_higgs2p_example.root");
    assert!(
        path.exists(),
        "{} is needed by these tests (../shared beside the workspace)",
        path.display()
    );
    path
}

/// Each event's values of a column as f64 (a scalar column: one value per event).
fn events_as_f64(column: &dyn Array) -> Vec<Vec<f64>> {
    use arrow::compute::cast;
    use arrow::datatypes::{DataType, Float64Type};
    let as_f64 = |a: &dyn Array| {
        cast(a, &DataType::Float64)
            .unwrap()
            .as_primitive::<Float64Type>()
            .values()
            .to_vec()
    };
    match column.as_list_opt::<i32>() {
        Some(list) => (0..list.len())
            .map(|i| as_f64(list.value(i).as_ref()))
            .collect(),
        None => as_f64(column).into_iter().map(|v| vec![v]).collect(),
    }
}

#[test]
fn delphes_collections_equal_uproots_values() {
    let text = std::fs::read_to_string(data("delphes_reference.json")).unwrap();
    let expected: serde_json::Value = serde_json::from_str(&text).unwrap();
    let tree = RootTree::open(delphes(), "Delphes").unwrap();
    assert_eq!(tree.entries(), expected["entries"].as_u64().unwrap());
    let branches = expected["branches"].as_object().unwrap();
    let columns: Vec<usize> = branches
        .keys()
        .map(|name| {
            tree.branch_index(name)
                .unwrap_or_else(|| panic!("no {name}"))
        })
        .collect();
    let batch = tree.read(&columns, 0, tree.entries() as usize).unwrap();
    for (name, want) in branches {
        let events = events_as_f64(batch.column_by_name(name).unwrap().as_ref());
        let lengths: Vec<u64> = events.iter().map(|e| e.len() as u64).collect();
        let want_lengths: Vec<u64> = want["lengths"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        assert_eq!(lengths, want_lengths, "{name}: values per event");
        for (i, (event, sum)) in events
            .iter()
            .zip(want["sums"].as_array().unwrap())
            .enumerate()
        {
            // The same additions in the same order; the tolerance is serde_json's parsing of
            // the expected sum (a few ulp), far below what one value decoded wrongly would add.
            let mine = event.iter().fold(0.0, |a, v| a + v);
            let scale = event.iter().map(|v| v.abs()).sum::<f64>();
            let want = sum.as_f64().unwrap();
            assert!(
                (mine - want).abs() <= 4.0 * f64::EPSILON * scale,
                "{name}: event {i}'s sum {mine}, uproot's {want}"
            );
        }
        let first: Vec<f64> = want["first"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        for (mine, want) in events[0].iter().zip(&first) {
            assert!(
                (mine - want).abs() <= 2.0 * f64::EPSILON * want.abs(),
                "{name}: first values {:?}, uproot's {first:?}",
                &events[0][..first.len()]
            );
        }
    }
}

#[test]
fn delphes_members_have_types_and_unsupported_ones_say_why() {
    let tree = RootTree::open(delphes(), "Delphes").unwrap();
    let branch = |name: &str| &tree.branches()[tree.branch_index(name).unwrap()];
    assert_eq!(branch("ParticleFlowCandidate.PT").type_name, "float[]");
    assert_eq!(branch("Particle.PID").type_name, "int32_t[]");
    assert_eq!(branch("Event.Number").type_name, "int64_t[]");
    assert_eq!(branch("Vertex.SumPT2").type_name, "double[]");
    assert_eq!(
        branch("ParticleFlowCandidate").type_name,
        "TClonesArray (object count)"
    );
    let unsupported = |name: &str| {
        let b = branch(name);
        (b.type_name.clone(), b.layout.clone().unwrap_err())
    };
    assert_eq!(
        branch("ParticleFlowCandidate.Particles").type_name,
        "TRefArray[]"
    );
    assert_eq!(
        branch("JetPUPPIAK8.SoftDroppedP4[5]").type_name,
        "TLorentzVector[5]"
    );
    let (_, why) = unsupported("Particle.fBits");
    assert!(why.contains("process id"), "{why}");
    let (t, why) = unsupported("JetPUPPIAK8.Tau[5]");
    assert_eq!(t, "float[5]");
    assert!(why.contains("2-D array"), "{why}");
    let e = message(
        tree.schema(&[tree.branch_index("JetPUPPIAK8.Tau[5]").unwrap()])
            .unwrap_err(),
    );
    assert!(
        e.contains("branch 'JetPUPPIAK8.Tau[5]'") && e.contains("float[5]"),
        "{e}"
    );
}

#[test]
fn delphes_ref_arrays_equal_uproots_and_point_at_the_referenced_objects() {
    let text = std::fs::read_to_string(data("delphes_reference.json")).unwrap();
    let expected: serde_json::Value = serde_json::from_str(&text).unwrap();
    let tree = RootTree::open(delphes(), "Delphes").unwrap();
    let numbers = |v: &serde_json::Value| -> Vec<u64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap())
            .collect()
    };
    let all = |name: &str| {
        let column = [tree.branch_index(name).unwrap()];
        tree.read(&column, 0, tree.entries() as usize).unwrap()
    };
    // One event's arrays, and all their ids (a slice's `values()` is the whole child array).
    let ids_of = |arrays: &ListArray| -> Vec<u64> {
        let offsets = arrays.value_offsets();
        let (lo, hi) = (offsets[0] as usize, offsets[arrays.len()] as usize);
        let ids = arrays
            .values()
            .as_primitive::<arrow::datatypes::UInt32Type>();
        ids.values()[lo..hi].iter().map(|&i| u64::from(i)).collect()
    };
    for (name, want) in expected["ref_arrays"].as_object().unwrap() {
        let batch = all(name);
        let events = batch.column(0).as_list::<i32>();
        let (mut objects, mut references, mut sums) = (vec![], vec![], vec![]);
        for e in 0..events.len() {
            let arrays = events.value(e);
            let ids = ids_of(arrays.as_list::<i32>());
            objects.push(arrays.len() as u64);
            references.push(ids.len() as u64);
            sums.push(ids.iter().sum::<u64>());
        }
        assert_eq!(
            objects,
            numbers(&want["objects"]),
            "{name}: objects per event"
        );
        assert_eq!(
            references,
            numbers(&want["references"]),
            "{name}: references"
        );
        assert_eq!(sums, numbers(&want["id_sums"]), "{name}: sums of the ids");
        let first = events.value(0);
        let first = ids_of(&first.as_list::<i32>().slice(0, 1));
        assert_eq!(
            first,
            numbers(&want["first"]),
            "{name}: event 0's first object"
        );
    }
    // The ids are the referenced objects' unique ids: every jet constituent is a candidate.
    let candidates = all("ParticleFlowCandidate.fUniqueID");
    let constituents = all("JetPUPPIAK8.Constituents");
    for e in 0..tree.entries() as usize {
        let known = candidates.column(0).as_list::<i32>().value(e);
        let known = known
            .as_primitive::<arrow::datatypes::UInt32Type>()
            .values();
        let jets = constituents.column(0).as_list::<i32>().value(e);
        let referenced = ids_of(jets.as_list::<i32>());
        assert!(!referenced.is_empty(), "event {e}");
        assert!(
            referenced.iter().all(|&id| known.contains(&(id as u32))),
            "event {e}"
        );
    }
}

/// The metadata reader on damaged `TTree` payloads (bytes changed, or cut): an error or a
/// result, never a panic (what a fuzzer would try first, run here on every test).
#[test]
fn damaged_tree_metadata_is_an_error_not_a_panic() {
    let path = delphes();
    let file = std::fs::File::open(&path).unwrap();
    let records = crate::records::scan(&file, &path).unwrap();
    let key = records
        .iter()
        .find(|r| r.class == "TTree" && r.name == "Delphes")
        .unwrap();
    let payload = crate::tree::payload(&file, &path, key, "tree").unwrap();
    let key_len = key.keylen as usize;
    assert!(crate::meta::read_tree(&payload, key_len).is_ok());
    let mut errors = 0;
    for at in (0..payload.len()).step_by(193) {
        for value in [0x00, 0xff, 0x40] {
            let mut bytes = payload.clone();
            bytes[at] = value;
            errors += usize::from(crate::meta::read_tree(&bytes, key_len).is_err());
        }
        errors += usize::from(crate::meta::read_tree(&payload[..at], key_len).is_err());
    }
    assert!(
        errors > payload.len() / 193,
        "cut payloads are all errors: {errors}"
    );
}

/// `TLorentzVector` members (arrays of five per jet, and one) read as uproot reads them: the
/// objects per event, the sum of their components in order, and the first object's.
#[test]
fn delphes_lorentz_vectors_equal_uproots() {
    let text = std::fs::read_to_string(data("delphes_reference.json")).unwrap();
    let expected: serde_json::Value = serde_json::from_str(&text).unwrap();
    let tree = RootTree::open(delphes(), "Delphes").unwrap();
    let floats = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    // Equal but for the last bit, which serde_json's default float parsing may round off.
    let same = |got: &[f64], want: &[f64]| {
        got.len() == want.len()
            && got
                .iter()
                .zip(want)
                .all(|(g, w)| (g - w).abs() <= 1e-15 * w.abs().max(1.0))
    };
    let vectors = expected["lorentz_vectors"].as_object().unwrap();
    assert_eq!(vectors.len(), 3);
    for (name, want) in vectors {
        let column = [tree.branch_index(name).unwrap()];
        let batch = tree.read(&column, 0, tree.entries() as usize).unwrap();
        let events = batch.column(0).as_list::<i32>();
        let (mut objects, mut sums) = (vec![], vec![]);
        for e in 0..events.len() {
            let event = events.value(e);
            let event = event.as_list::<i32>();
            let per_object = if name.ends_with("[5]") { 20 } else { 4 };
            let values: Vec<f64> = (0..event.len())
                .flat_map(|o| {
                    let object = event.value(o);
                    assert_eq!(object.len(), per_object, "{name}: event {e}");
                    object.as_primitive::<Float64Type>().values().to_vec()
                })
                .collect();
            objects.push(event.len() as f64);
            sums.push(values.iter().sum::<f64>());
            if e == 0 {
                let first = event.value(0);
                let first = first.as_primitive::<Float64Type>().values().to_vec();
                let want = floats(&want["first"]);
                assert!(
                    same(&first, &want),
                    "{name}: event 0's first object {first:?}"
                );
            }
        }
        assert_eq!(
            objects,
            floats(&want["objects"]),
            "{name}: objects per event"
        );
        let want = floats(&want["sums"]);
        assert!(
            same(&sums, &want),
            "{name}: sums {sums:?}, uproot's {want:?}"
        );
    }
}
