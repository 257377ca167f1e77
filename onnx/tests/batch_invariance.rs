//! An item's scores depend on the item alone, never on the items that share its model call:
//! in batches of any size and in any company, every item gives the same bits as when it is run
//! alone. This is what makes a job's inference scores independent of its `batch_size`
//! (`tests/determinism.rs` checks it on whole jobs).

mod common;

use common::shared_model;
use hh4b_onnx::synthetic_items;
use hh4b_onnx::{Batching, OnnxModel, SequenceItem, run_items};
use std::path::{Path, PathBuf};

/// Item lengths around the multiples of the SIMD widths and up to the models' 128 particles.
const LENGTHS: [usize; 14] = [1, 2, 5, 7, 8, 9, 16, 17, 23, 31, 33, 64, 100, 128];

fn committed_model(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models")
        .join(name)
}

fn run(model: &OnnxModel, items: &[SequenceItem], max_batch: usize) -> Vec<Vec<u32>> {
    run_items(model, items, Batching { max_batch })
        .unwrap()
        .iter()
        .map(|row| row.iter().map(|x| x.to_bits()).collect())
        .collect()
}

fn assert_scores_depend_on_the_item_alone(path: &Path) {
    let model = OnnxModel::shared(path).unwrap();
    let items: Vec<SequenceItem> = LENGTHS
        .iter()
        .flat_map(|&n| synthetic_items(&model, 1, n))
        .collect();
    let alone: Vec<Vec<u32>> = items
        .iter()
        .map(|item| run(&model, std::slice::from_ref(item), 1).remove(0))
        .collect();
    let check = |got: Vec<Vec<u32>>, picked: &[usize], how: &str| {
        for (row, &i) in got.iter().zip(picked) {
            assert!(
                *row == alone[i],
                "{}: the item of {} particles gives other scores {how} than alone",
                path.display(),
                items[i].len
            );
        }
    };
    let every: Vec<usize> = (0..items.len()).collect();
    for max_batch in [2, 3, 16, 64] {
        check(
            run(&model, &items, max_batch),
            &every,
            &format!("in batches of {max_batch}"),
        );
    }
    // Other company: every second item, and each item beside a copy of the longest.
    let odd: Vec<usize> = (1..items.len()).step_by(2).collect();
    let subset: Vec<SequenceItem> = odd.iter().map(|&i| items[i].clone()).collect();
    check(run(&model, &subset, 16), &odd, "among every second item");
    let longest = items.last().unwrap().clone();
    for (i, item) in items.iter().enumerate() {
        let pair = [item.clone(), longest.clone()];
        check(
            run(&model, &pair, 2).into_iter().take(1).collect(),
            &[i],
            "beside the longest item",
        );
    }
}

#[test]
fn toy_part_scores_do_not_depend_on_the_batch() {
    assert_scores_depend_on_the_item_alone(&committed_model("part_toy_seed1.onnx"));
}

#[test]
fn toy_btag_scores_do_not_depend_on_the_batch() {
    assert_scores_depend_on_the_item_alone(&committed_model("btag_toy.onnx"));
}

#[test]
fn published_sophonak4_scores_do_not_depend_on_the_batch() {
    assert_scores_depend_on_the_item_alone(&shared_model("sophonak4.onnx"));
}
