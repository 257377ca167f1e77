//! The discretised p(m_h1, m_h2): a symmetric 16 × 16 grid over 40–200 GeV built from the
//! classifier's 136 mass-class scores.

use thiserror::Error;

/// Cells per axis.
pub const GRID_SIZE: usize = 16;
/// Cells in the grid.
pub const N_CELLS: usize = GRID_SIZE * GRID_SIZE;
/// Mass classes of the classifier: the upper triangle (i ≤ j) of the grid.
pub const N_MASS_CLASSES: usize = GRID_SIZE * (GRID_SIZE + 1) / 2;
/// Full classifier output: the 136 mass classes, then QCD, then "other background".
pub const N_SCORES_WITH_BACKGROUNDS: usize = N_MASS_CLASSES + 2;
/// Lower edge of the mass range, GeV.
pub const MASS_MIN: f64 = 40.0;
/// Upper edge of the mass range, GeV.
pub const MASS_MAX: f64 = 200.0;
/// Cell width, GeV.
pub const CELL_WIDTH: f64 = 10.0;

/// Centre (GeV) of cell `i` along either axis.
pub fn cell_centre(i: usize) -> f64 {
    MASS_MIN + CELL_WIDTH * (i as f64 + 0.5)
}

/// Index of the cell holding mass `m` (GeV); `None` outside [40, 200) or for NaN.
pub fn cell_index(m: f64) -> Option<usize> {
    let x = (m - MASS_MIN) / CELL_WIDTH;
    // `x >= 0.0` is false for NaN, so NaN lands in `None` as well.
    (x >= 0.0 && x < GRID_SIZE as f64).then_some(x as usize)
}

/// Why scores could not be turned into a grid.
#[derive(Error, Debug, Clone, Copy, PartialEq)]
pub enum GridError {
    /// Neither 136 nor 138 scores.
    #[error("expected {N_MASS_CLASSES} or {N_SCORES_WITH_BACKGROUNDS} scores, got {0}")]
    Length(usize),
    /// A mass-class score is NaN or infinite.
    #[error("score {0} is not finite")]
    NonFinite(usize),
    /// A mass-class score is negative.
    #[error("score {0} is negative")]
    Negative(usize),
    /// The mass-class scores sum to zero: there is no density to normalise.
    #[error("the mass-class scores sum to zero")]
    Empty,
}

/// A symmetric, unit-sum 16 × 16 density; cell (i, j) covers m_h1 in bin i and m_h2 in bin j.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    cells: [f64; N_CELLS],
}

impl Grid {
    /// Builds the grid from 136 (or 138: the last two are ignored) scores: upper triangle in
    /// row-major order (i ≤ j), symmetrised as (H + Hᵀ)/2, normalised to unit sum.
    pub fn from_scores(scores: &[f32]) -> Result<Self, GridError> {
        if scores.len() != N_MASS_CLASSES && scores.len() != N_SCORES_WITH_BACKGROUNDS {
            return Err(GridError::Length(scores.len()));
        }
        check_values(scores[..N_MASS_CLASSES].iter().map(|&s| f64::from(s)))?;
        Self::normalised(fill_upper(scores))
    }

    /// Builds the grid from a full 16 × 16 row-major array (for synthetic inputs): symmetrised
    /// as (H + Hᵀ)/2 and normalised to unit sum.
    pub fn from_cells(cells: &[f64; N_CELLS]) -> Result<Self, GridError> {
        check_values(cells.iter().copied())?;
        let mut sym = [0.0; N_CELLS];
        for i in 0..GRID_SIZE {
            for j in 0..GRID_SIZE {
                sym[i * GRID_SIZE + j] =
                    0.5 * (cells[i * GRID_SIZE + j] + cells[j * GRID_SIZE + i]);
            }
        }
        Self::normalised(sym)
    }

    fn normalised(mut cells: [f64; N_CELLS]) -> Result<Self, GridError> {
        let sum: f64 = cells.iter().sum();
        // A sum that overflows to infinity cannot be normalised either.
        if !(sum > 0.0 && sum.is_finite()) {
            return Err(GridError::Empty);
        }
        cells.iter_mut().for_each(|c| *c /= sum);
        Ok(Self { cells })
    }

    /// The 256 cell values, row-major (index i · 16 + j).
    pub fn cells(&self) -> &[f64; N_CELLS] {
        &self.cells
    }

    /// Value of cell (i, j); 0 outside the grid.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        if i < GRID_SIZE && j < GRID_SIZE {
            self.cells[i * GRID_SIZE + j]
        } else {
            0.0
        }
    }

    /// The paper's simple baseline: centre of the most probable cell, folded to m1 ≤ m2
    /// (ties go to the first cell in row-major order).
    pub fn max_bin(&self) -> (f64, f64) {
        max_bin_of(&self.cells)
    }

    /// Row and column (i ≤ j) of the most probable cell.
    pub(crate) fn max_cell(&self) -> (usize, usize) {
        argmax_upper(&self.cells)
    }
}

/// Max-bin estimate of scores that did not make a valid grid: bad values count as zero, so
/// the fallback of a failed event is still a definite cell (the first one if nothing is left).
pub(crate) fn max_bin_lenient(scores: &[f32]) -> (f64, f64) {
    max_bin_of(&fill_upper(scores))
}

fn check_values(values: impl Iterator<Item = f64>) -> Result<(), GridError> {
    for (index, v) in values.enumerate() {
        if !v.is_finite() {
            return Err(GridError::NonFinite(index));
        }
        if v < 0.0 {
            return Err(GridError::Negative(index));
        }
    }
    Ok(())
}

/// (H + Hᵀ)/2 of the upper-triangle scores, unnormalised. Off-diagonal classes cover both
/// (i, j) and (j, i), so each of the two cells gets half; diagonal classes keep their score.
/// Non-finite or negative scores and missing entries count as zero.
fn fill_upper(scores: &[f32]) -> [f64; N_CELLS] {
    let mut cells = [0.0; N_CELLS];
    let mut k = 0;
    for i in 0..GRID_SIZE {
        for j in i..GRID_SIZE {
            let s = scores.get(k).map_or(0.0, |&s| f64::from(s));
            let s = if s.is_finite() && s > 0.0 { s } else { 0.0 };
            if i == j {
                cells[i * GRID_SIZE + j] = s;
            } else {
                cells[i * GRID_SIZE + j] = 0.5 * s;
                cells[j * GRID_SIZE + i] = 0.5 * s;
            }
            k += 1;
        }
    }
    cells
}

fn max_bin_of(cells: &[f64; N_CELLS]) -> (f64, f64) {
    let (i, j) = argmax_upper(cells);
    (cell_centre(i), cell_centre(j))
}

fn argmax_upper(cells: &[f64; N_CELLS]) -> (usize, usize) {
    let mut best = (0, 0);
    let mut best_value = f64::NEG_INFINITY;
    for i in 0..GRID_SIZE {
        for j in i..GRID_SIZE {
            let v = cells[i * GRID_SIZE + j];
            if v > best_value {
                best_value = v;
                best = (i, j);
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn upper_triangle_order_and_symmetrisation() {
        let mut scores = vec![0.0f32; N_SCORES_WITH_BACKGROUNDS];
        scores[0] = 1.0; // (0, 0)
        scores[1] = 2.0; // (0, 1)
        scores[16] = 4.0; // (1, 1)
        scores[136] = 100.0; // QCD score: ignored
        let g = Grid::from_scores(&scores).unwrap();
        assert!((g.get(0, 0) - 1.0 / 7.0).abs() < 1e-12);
        assert!((g.get(0, 1) - 1.0 / 7.0).abs() < 1e-12);
        assert!((g.get(1, 0) - 1.0 / 7.0).abs() < 1e-12);
        assert!((g.get(1, 1) - 4.0 / 7.0).abs() < 1e-12);
        assert_eq!(g.max_bin(), (55.0, 55.0));
    }

    #[test]
    fn last_class_is_the_top_right_corner() {
        let mut scores = vec![0.0f32; N_MASS_CLASSES];
        scores[N_MASS_CLASSES - 1] = 1.0;
        assert_eq!(
            Grid::from_scores(&scores).unwrap().max_bin(),
            (195.0, 195.0)
        );
        scores[N_MASS_CLASSES - 1] = 0.0;
        scores[15] = 1.0; // (0, 15)
        assert_eq!(Grid::from_scores(&scores).unwrap().max_bin(), (45.0, 195.0));
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert_eq!(Grid::from_scores(&[0.5; 10]), Err(GridError::Length(10)));
        assert_eq!(Grid::from_scores(&[0.0; 136]), Err(GridError::Empty));
        let mut s = [0.1f32; 136];
        s[7] = f32::NAN;
        assert_eq!(Grid::from_scores(&s), Err(GridError::NonFinite(7)));
        s[7] = -0.1;
        assert_eq!(Grid::from_scores(&s), Err(GridError::Negative(7)));
        assert_eq!(max_bin_lenient(&[f32::NAN; 3]), (45.0, 45.0));
    }

    #[test]
    fn cell_lookup() {
        assert_eq!(cell_index(40.0), Some(0));
        assert_eq!(cell_index(199.9), Some(15));
        assert_eq!(cell_index(200.0), None);
        assert_eq!(cell_index(f64::NAN), None);
        assert_eq!(cell_centre(15), 195.0);
    }
}
