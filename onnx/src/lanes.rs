//! Reductions of f32 rows in sixteen independent lanes.
//!
//! Why: a plain `iter().sum()` or `fold(max)` waits on every step for the one before, and the
//! compiler may not reorder float additions; sixteen running lanes let it issue vector
//! instructions on any x86-64 (SSE2 upwards) without `unsafe`. They are inlined into their
//! callers, so a caller compiled per instruction set ([`hh4b_simd`]) gets them in AVX2 too. The order of
//! the additions depends only on the row's length, never on where it starts in memory, so the
//! results are the same run to run. Element i always goes to lane i mod 16, so a row lengthened
//! by padded keys (exact zeros in a sum, −∞ in a maximum) gives the same bits: an item's scores
//! do not depend on the batch it is padded into (modules/tests/batch_invariance.rs).

/// Independent partial results per row: enough to fill two AVX or four SSE registers.
const LANES: usize = 16;

/// The sum of `f` over `row`.
#[inline(always)]
pub fn lane_sum(row: &[f32], f: impl Fn(f32) -> f32) -> f32 {
    let (chunks, tail) = row.as_chunks::<LANES>();
    let mut lanes = [0f32; LANES];
    for chunk in chunks {
        for (lane, &x) in lanes.iter_mut().zip(chunk) {
            *lane += f(x);
        }
    }
    for (lane, x) in lanes.iter_mut().zip(padded(tail, 0.0, &f)) {
        *lane += x;
    }
    fold_halves(lanes, |a, b| a + b)
}

/// The largest value of `row` (−∞ for an empty row; NaNs are passed over, as by `f32::max`).
#[inline(always)]
pub fn lane_max(row: &[f32]) -> f32 {
    let (chunks, tail) = row.as_chunks::<LANES>();
    let mut lanes = [f32::NEG_INFINITY; LANES];
    for chunk in chunks
        .iter()
        .chain([&padded(tail, f32::NEG_INFINITY, &|x| x)])
    {
        for (lane, &x) in lanes.iter_mut().zip(chunk) {
            *lane = lane.max(x);
        }
    }
    fold_halves(lanes, f32::max)
}

/// `f` of the tail's values, then `neutral` (for which `f` is not called) up to a full
/// chunk: the tail takes the lanes' vector operations too (SophonAK4's class blocks have
/// rows of 17).
#[inline(always)]
fn padded(tail: &[f32], neutral: f32, f: &impl Fn(f32) -> f32) -> [f32; LANES] {
    let mut chunk = [neutral; LANES];
    for (c, &x) in chunk.iter_mut().zip(tail) {
        *c = f(x);
    }
    chunk
}

/// The lanes combined by halves (8 + 8, then 4 + 4, ...): four dependent steps instead of
/// fifteen, which is what short rows (16 keys) pay most for.
#[inline(always)]
fn fold_halves(mut lanes: [f32; LANES], combine: impl Fn(f32, f32) -> f32) -> f32 {
    let mut width = LANES;
    while width > 1 {
        width /= 2;
        for i in 0..width {
            lanes[i] = combine(lanes[i], lanes[i + width]);
        }
    }
    lanes[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sums_and_maxima_cover_the_full_lanes_and_the_tail() {
        // 37 values: two chunks of sixteen and a tail of five.
        let row: Vec<f32> = (0..37).map(|i| ((i * 7) % 37) as f32 - 18.0).collect();
        let plain: f32 = row.iter().map(|x| x * x).sum();
        assert!((lane_sum(&row, |x| x * x) - plain).abs() < 1e-3);
        assert_eq!(lane_max(&row), 18.0);
        assert_eq!(
            lane_max(&row[..3]),
            row[..3].iter().fold(f32::MIN, |m, &x| m.max(x))
        );
        assert_eq!(lane_max(&[]), f32::NEG_INFINITY);
        assert_eq!(lane_sum(&[], |x| x), 0.0);
    }
}
