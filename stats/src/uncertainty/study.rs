//! The toy study: Poisson toys of ZZ + QCD in the fit region, one yield fit per toy, and the
//! spreads of the fitted ZZ yield in the ZZ window and of the QCD yield in the HH window.

use super::fit::{YieldFit, fit_yields};
use super::shape_fit::FittedShape;
use super::shapes::{Ellipse, Integrals, Region, ZzShape, integrate};
use crate::error::{Result, StatsError};
use hh4b_massfit::{Background, Tails};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Poisson};
use rayon::prelude::*;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Expected yields (the paper: 64.0 ZZ and 738 QCD events "in the region"), in the whole
/// square [min, max]² unless `counted_in = "fit"` says the fit region.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Yields {
    /// ZZ events.
    pub zz: f64,
    /// QCD events.
    pub qcd: f64,
    /// Where they are counted.
    #[serde(default)]
    pub counted_in: CountedIn,
}

/// Where a study's yields are counted: the paper's "in the region" can be read either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CountedIn {
    /// The whole square [min, max]², masks included (the default).
    #[default]
    Square,
    /// The fit region: the square less the masks.
    Fit,
}

/// The windows the fitted yields are quoted in.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Windows {
    /// Around (m_Z, m_Z): where the ZZ yield is quoted.
    pub zz: Ellipse,
    /// Around (m_H, m_H): where the QCD yield is quoted (inside the masked region: the fit
    /// extrapolates the QCD shape into it).
    pub hh: Ellipse,
}

/// How many toys, and the seed they are made from.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToySettings {
    /// Number of toy experiments.
    #[serde(default = "default_count")]
    pub count: usize,
    /// Seed: toy i is made from (seed, i) alone, so results do not depend on the threads.
    #[serde(default = "default_seed")]
    pub seed: u64,
}

fn default_count() -> usize {
    2000
}
fn default_seed() -> u64 {
    1
}

impl Default for ToySettings {
    fn default() -> Self {
        ToySettings {
            count: default_count(),
            seed: default_seed(),
        }
    }
}

/// Where the shapes and yields come from when they are fitted to a job's ntuples: a samples
/// file (its `events` view gives `weight`) and, per component, which events.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NtupleSelection {
    /// The job's samples file (relative to the study file; `{out}` is the job's output
    /// directory, given on the command line).
    pub samples: PathBuf,
    /// SQL condition on the `events` view selecting the ZZ events (e.g. a D threshold).
    pub zz: String,
    /// SQL condition selecting the QCD events.
    pub qcd: String,
    /// The column of m_h1 (default `m1`).
    #[serde(default = "default_m1")]
    pub m1: String,
    /// The column of m_h2 (default `m2`).
    #[serde(default = "default_m2")]
    pub m2: String,
}

fn default_m1() -> String {
    "m1".into()
}
fn default_m2() -> String {
    "m2".into()
}

/// The study as its TOML file writes it (docs/STATISTICS.md, "Uncertainty schemes"): yields
/// and shapes given, or `[ntuple]` to fit the shapes to a job's events (a given `[zz_shape]`
/// is then the fit's start and gives its tails), with the yields of those events unless
/// `[yields]` gives them.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintyStudy {
    /// The fit region and its masks.
    pub region: Region,
    /// Expected yields (in the square unless they say the fit region).
    #[serde(default)]
    pub yields: Option<Yields>,
    /// Where the fitted yields are quoted.
    pub windows: Windows,
    /// The ZZ shape.
    #[serde(default)]
    pub zz_shape: Option<ZzShape>,
    /// The QCD shape: the paper's smooth background function, symmetrised (its amplitude
    /// cancels in the normalisation; 1 when omitted).
    #[serde(default)]
    pub qcd_shape: Option<Background>,
    /// The events the yields and shapes are fitted from, instead of `yields` and the shapes.
    #[serde(default)]
    pub ntuple: Option<NtupleSelection>,
    /// The toys.
    #[serde(default)]
    pub toys: ToySettings,
}

/// The ZZ shape a fit to events starts from when the study gives none: the peak at m_Z, and
/// the widths and tails of configs/uncertainty_paper.toml.
pub const DEFAULT_ZZ_START: ZzShape = ZzShape {
    mass: 91.19,
    sigma_along: 10.0,
    sigma_across: 6.5,
    tails_along: Tails {
        alpha_lo: 1.0,
        n_lo: 3.0,
        alpha_hi: 1.5,
        n_hi: 5.0,
    },
    tails_across: Tails {
        alpha_lo: 1.5,
        n_lo: 5.0,
        alpha_hi: 1.5,
        n_hi: 5.0,
    },
};

/// Mean and standard deviation of a quantity over the toys.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// Mean.
    pub mean: f64,
    /// Standard deviation (n − 1 in the denominator).
    pub std: f64,
}

impl Spread {
    fn of(values: &[f64]) -> Spread {
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        Spread {
            mean,
            std: var.sqrt(),
        }
    }

    /// std / mean: the relative uncertainty the paper quotes (a [`StudyResult`]'s means are
    /// positive: [`PreparedStudy::run`] refuses others).
    pub fn relative(&self) -> f64 {
        self.std / self.mean
    }
}

/// What the study found.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyResult {
    /// Toys whose fit converged.
    pub toys: usize,
    /// Toys whose fit did not converge (left out of the spreads).
    pub failed: usize,
    /// Expected ZZ and QCD events in the fit region (the toys' Poisson means).
    pub expected_in_fit: [f64; 2],
    /// Expected ZZ events in the ZZ window and QCD events in the HH window.
    pub expected_in_windows: [f64; 2],
    /// The fitted ZZ yield in the ZZ window.
    pub zz_in_window: Spread,
    /// The fitted QCD yield in the HH window.
    pub qcd_in_window: Spread,
    /// Pulls (fitted − expected) / error of the ZZ yield in the fit region.
    pub zz_pull: Spread,
    /// Pulls of the QCD yield in the fit region.
    pub qcd_pull: Spread,
}

fn invalid(origin: &str, message: String) -> StatsError {
    StatsError::Study {
        origin: origin.to_string(),
        message,
    }
}

impl UncertaintyStudy {
    /// Reads a study file.
    pub fn from_path(path: &Path) -> Result<UncertaintyStudy> {
        let text = std::fs::read_to_string(path).map_err(|source| StatsError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut study = UncertaintyStudy::from_toml_str(&text, &path.display().to_string())?;
        // A path written in a file is relative to the file's folder.
        if let Some(n) = &mut study.ntuple {
            n.samples = path.parent().unwrap_or(Path::new("")).join(&n.samples);
        }
        Ok(study)
    }

    /// The study with fitted shapes in place of its `[ntuple]`, and the fitted events' yields
    /// unless it gives `[yields]`.
    pub fn with_fitted(
        &self,
        zz: &FittedShape<ZzShape, 3>,
        qcd: &FittedShape<Background, 2>,
    ) -> UncertaintyStudy {
        UncertaintyStudy {
            yields: Some(self.yields.unwrap_or(Yields {
                zz: zz.yield_in_square,
                qcd: qcd.yield_in_square,
                counted_in: CountedIn::Square,
            })),
            zz_shape: Some(zz.shape),
            qcd_shape: Some(qcd.shape),
            ntuple: None,
            ..self.clone()
        }
    }

    /// Parses a study from TOML text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<UncertaintyStudy> {
        toml::from_str(text).map_err(|source| StatsError::Toml {
            origin: origin.to_string(),
            source,
        })
    }

    /// Checks the inputs and integrates the shapes; every problem is named.
    pub fn prepare(&self, origin: &str) -> Result<PreparedStudy> {
        let (Some(yields), Some(zz_shape), Some(qcd_shape)) =
            (self.yields, self.zz_shape, self.qcd_shape)
        else {
            let message = match &self.ntuple {
                Some(_) => "its [ntuple] must be fitted first (hh4b stats uncertainty does)",
                None => "it needs [yields], [zz_shape] and [qcd_shape], or [ntuple] to fit them",
            };
            return Err(invalid(origin, message.into()));
        };
        let problems = self.input_problems(&yields, &zz_shape, &qcd_shape);
        if !problems.is_empty() {
            return Err(invalid(origin, problems.join("; ")));
        }
        let r = &self.region;
        let windows = [self.windows.zz, self.windows.hh];
        let zz = integrate(|x, y| zz_shape.density(x, y), r, &windows);
        let qcd = integrate(|x, y| qcd_shape.symmetric_value(x, y), r, &windows);
        let problems = self.integral_problems(&zz, &qcd);
        if !problems.is_empty() {
            return Err(invalid(origin, problems.join("; ")));
        }
        let expected_in_fit = match yields.counted_in {
            CountedIn::Square => [
                yields.zz * zz.fit / zz.square,
                yields.qcd * qcd.fit / qcd.square,
            ],
            CountedIn::Fit => [yields.zz, yields.qcd],
        };
        Ok(PreparedStudy {
            region: self.region.clone(),
            zz_shape,
            qcd_shape,
            expected_in_fit,
            zz,
            qcd,
        })
    }

    /// What is wrong with the region, the yields, the shapes' parameters and the toy count.
    fn input_problems(&self, yields: &Yields, z: &ZzShape, qcd_shape: &Background) -> Vec<String> {
        let mut problems = Vec::new();
        let r = &self.region;
        if !(r.min.is_finite() && r.max.is_finite() && r.min > 0.0 && r.max > r.min) {
            problems.push(format!(
                "region [{}, {}] must have 0 < min < max",
                r.min, r.max
            ));
        }
        for (name, value) in [
            ("yields.zz", yields.zz),
            ("yields.qcd", yields.qcd),
            ("zz_shape.sigma_along", z.sigma_along),
            ("zz_shape.sigma_across", z.sigma_across),
        ] {
            if !(value.is_finite() && value > 0.0) {
                problems.push(format!("{name} = {value} must be finite and > 0"));
            }
        }
        for (name, t) in [
            ("tails_along", z.tails_along),
            ("tails_across", z.tails_across),
        ] {
            if [t.alpha_lo, t.alpha_hi].iter().any(|a| !(*a > 0.0))
                || [t.n_lo, t.n_hi].iter().any(|n| !(*n > 1.0))
            {
                problems.push(format!("zz_shape.{name}: alphas must be > 0 and n > 1"));
            }
        }
        if !(qcd_shape.x_c > 0.0 && qcd_shape.y_c > 0.0) {
            problems.push("qcd_shape: x_c and y_c must be > 0 (they enter logarithms)".into());
        }
        if self.toys.count < 2 {
            problems.push(format!(
                "toys.count = {} must be at least 2",
                self.toys.count
            ));
        }
        problems
    }

    /// What is wrong with the shapes over the square, the fit region and the windows.
    fn integral_problems(&self, zz: &Integrals, qcd: &Integrals) -> Vec<String> {
        let mut problems = Vec::new();
        let (low, x, y) = qcd.min_in_square;
        if !(low > 0.0) {
            problems.push(format!(
                "the QCD shape is {low:.4} at ({x:.1}, {y:.1}) GeV: it must be positive over the \
                 whole square"
            ));
        }
        for (name, i) in [("ZZ", zz), ("QCD", qcd)] {
            if !(i.fit > 0.0) {
                problems.push(format!(
                    "the {name} shape has nothing in the fit region (are the masks covering it?)"
                ));
            }
        }
        // An empty window would make every fitted window yield 0 and its spread 0/0.
        let r = &self.region;
        for (name, window, shape, held) in [
            ("zz", self.windows.zz, "ZZ", zz.windows[0]),
            ("hh", self.windows.hh, "QCD", qcd.windows[1]),
        ] {
            if !(held > 0.0) {
                problems.push(format!(
                    "windows.{name} ({window}) holds none of the {shape} shape: it must overlap \
                     the square [{}, {}]² and have a, b > 0",
                    r.min, r.max
                ));
            }
        }
        problems
    }
}

/// A checked study with its shapes integrated, ready for toys.
#[derive(Debug, Clone)]
pub struct PreparedStudy {
    region: Region,
    zz_shape: ZzShape,
    qcd_shape: Background,
    expected_in_fit: [f64; 2],
    zz: Integrals,
    qcd: Integrals,
}

fn toys_error(message: String) -> StatsError {
    StatsError::Study {
        origin: "toys".into(),
        message,
    }
}

/// `spread` of the fitted `what` if its mean is positive: its relative spread std / mean is
/// then the uncertainty; at a mean ≤ 0 it would be negative, infinite or NaN.
fn positive_mean(spread: Spread, what: &str) -> Result<Spread> {
    match spread.mean.is_finite() && spread.mean > 0.0 {
        true => Ok(spread),
        false => Err(toys_error(format!(
            "the mean fitted {what} is {}: no relative spread without a positive mean \
             (is the expected yield too small for the toys to tell it from zero?)",
            spread.mean
        ))),
    }
}

/// splitmix64: distinct (seed, toy) give distinct, well-mixed streams.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl PreparedStudy {
    /// Expected ZZ and QCD events in the fit region.
    pub fn expected_in_fit(&self) -> [f64; 2] {
        self.expected_in_fit
    }

    /// Fraction of each shape in its quoting window relative to the fit region.
    fn window_fractions(&self) -> [f64; 2] {
        [
            self.zz.windows[0] / self.zz.fit,
            self.qcd.windows[1] / self.qcd.fit,
        ]
    }

    /// Points of one component drawn in the fit region by accept–reject under `ceiling`.
    fn sample(
        &self,
        rng: &mut Xoshiro256PlusPlus,
        n: u64,
        density: impl Fn(f64, f64) -> f64,
        ceiling: f64,
    ) -> Vec<(f64, f64)> {
        let r = &self.region;
        let mut points = Vec::with_capacity(n as usize);
        while (points.len() as u64) < n {
            let x = r.min + (r.max - r.min) * rng.random::<f64>();
            let y = r.min + (r.max - r.min) * rng.random::<f64>();
            if r.in_fit(x, y) && rng.random::<f64>() * ceiling < density(x, y) {
                points.push((x, y));
            }
        }
        points
    }

    /// Toy `index` of `seed`: its events, fitted.
    pub fn toy(&self, seed: u64, index: u64) -> Option<YieldFit> {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(mix(mix(seed) ^ index));
        let count = |rng: &mut Xoshiro256PlusPlus, mean: f64| {
            Poisson::new(mean).map_or(0, |p| p.sample(rng) as u64)
        };
        let n_zz = count(&mut rng, self.expected_in_fit[0]);
        let n_qcd = count(&mut rng, self.expected_in_fit[1]);
        let (zz, qcd) = (&self.zz_shape, &self.qcd_shape);
        // A sum of two DCBs peaking at 1 never exceeds 2; the grid's maximum of the smooth QCD
        // shape is exceeded between grid points by far less than 5 %.
        let mut events = self.sample(&mut rng, n_zz, |x, y| zz.density(x, y), 2.0);
        events.extend(self.sample(
            &mut rng,
            n_qcd,
            |x, y| qcd.symmetric_value(x, y),
            1.05 * self.qcd.max_in_fit,
        ));
        let f_s: Vec<f64> = events
            .iter()
            .map(|&(x, y)| zz.density(x, y) / self.zz.fit)
            .collect();
        let f_b: Vec<f64> = events
            .iter()
            .map(|&(x, y)| qcd.symmetric_value(x, y) / self.qcd.fit)
            .collect();
        fit_yields(&f_s, &f_b, self.expected_in_fit)
    }

    /// Runs `count` toys from `seed` in parallel (on the current rayon pool); `on_toy` is
    /// called once per finished toy (a progress bar). The result is the same for any number
    /// of threads.
    pub fn run(&self, count: usize, seed: u64, on_toy: &(dyn Fn() + Sync)) -> Result<StudyResult> {
        let fits: Vec<Option<YieldFit>> = (0..count as u64)
            .into_par_iter()
            .map(|i| {
                let fit = self.toy(seed, i);
                on_toy();
                fit
            })
            .collect();
        let ok: Vec<YieldFit> = fits.iter().flatten().copied().collect();
        let failed = count - ok.len();
        let [e_zz, e_qcd] = self.expected_in_fit;
        if ok.len() < 2 {
            // A toy without events (or with too few to tell two yields apart) has no fit.
            return Err(toys_error(format!(
                "{failed} of {count} toy fits did not converge (expected in the fit region: \
                 ZZ {e_zz:.3}, QCD {e_qcd:.3} events; are the yields too small?)"
            )));
        }
        let [f_zz, f_qcd] = self.window_fractions();
        let column =
            |f: &dyn Fn(&YieldFit) -> f64| Spread::of(&ok.iter().map(f).collect::<Vec<_>>());
        Ok(StudyResult {
            toys: ok.len(),
            failed,
            expected_in_fit: self.expected_in_fit,
            expected_in_windows: [e_zz * f_zz, e_qcd * f_qcd],
            zz_in_window: positive_mean(column(&|t| t.signal * f_zz), "ZZ yield in the ZZ window")?,
            qcd_in_window: positive_mean(
                column(&|t| t.background * f_qcd),
                "QCD yield in the HH window",
            )?,
            zz_pull: column(&|t| (t.signal - e_zz) / t.signal_error),
            qcd_pull: column(&|t| (t.background - e_qcd) / t.background_error),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's stated inputs with the assumed shape parameters of
    /// configs/uncertainty_paper.toml.
    const PAPER: &str = include_str!("../../../configs/uncertainty_paper.toml");

    fn prepared(text: &str) -> Result<PreparedStudy> {
        UncertaintyStudy::from_toml_str(text, "study.toml")?.prepare("study.toml")
    }

    #[test]
    fn pulls_are_unbiased_and_of_unit_width() {
        let p = prepared(PAPER).unwrap();
        let r = p.run(1000, 7, &|| {}).unwrap();
        assert_eq!(r.failed, 0);
        for pull in [r.zz_pull, r.qcd_pull] {
            assert!(pull.mean.abs() < 0.1, "{r:?}");
            assert!((pull.std - 1.0).abs() < 0.08, "{r:?}");
        }
        // The mean fitted yields are the expected ones.
        for (spread, expected) in [r.zz_in_window, r.qcd_in_window]
            .iter()
            .zip(r.expected_in_windows)
        {
            assert!(
                (spread.mean - expected).abs() < 3.0 * spread.std / 1000f64.sqrt(),
                "{r:?}"
            );
        }
    }

    #[test]
    fn the_masks_keep_events_out_and_the_qcd_window_is_extrapolated() {
        let p = prepared(PAPER).unwrap();
        // No toy event falls in a mask.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let qcd = p.qcd_shape;
        let points = p.sample(
            &mut rng,
            5000,
            |x, y| qcd.symmetric_value(x, y),
            1.05 * p.qcd.max_in_fit,
        );
        for m in &p.region.masks {
            assert!(!points.iter().any(|&(x, y)| m.contains(x, y)));
        }
        // The HH window is masked: none of it is in the fit region, yet its QCD yield is quoted.
        assert!(p.qcd.windows[1] > 0.0 && p.window_fractions()[1] > 0.0);
        let fraction_masked = 1.0 - p.qcd.fit / p.qcd.square;
        assert!(
            fraction_masked > 0.05 && fraction_masked < 0.3,
            "{fraction_masked}"
        );
        // The same toy twice is the same numbers; another seed is not.
        assert_eq!(p.toy(1, 5), p.toy(1, 5));
        assert_ne!(p.toy(1, 5), p.toy(2, 5));
    }

    #[test]
    fn bad_inputs_are_named() {
        let negative = PAPER.replace("s_x = -0.006", "s_x = -0.05");
        let e = prepared(&negative).unwrap_err().to_string();
        assert!(
            e.contains("the QCD shape is") && e.contains("must be positive"),
            "{e}"
        );
        let zero = PAPER.replace("qcd = 738.0", "qcd = 0.0");
        let e = prepared(&zero).unwrap_err().to_string();
        assert!(e.contains("yields.qcd = 0 must be finite and > 0"), "{e}");
        for (right, typo) in [("sigma_along", "sigma_alon"), ("l_y", "l_z")] {
            let e = prepared(&PAPER.replace(right, typo))
                .unwrap_err()
                .to_string();
            assert!(e.contains("study.toml") && e.contains(typo), "{e}");
        }
        let covered = PAPER.replace(
            "masks = [",
            "masks = [{ centre = [120.0, 120.0], a = 200.0, b = 200.0 }, ",
        );
        let e = prepared(&covered).unwrap_err().to_string();
        assert!(e.contains("nothing in the fit region"), "{e}");
        // An HH window off the square would quote 0 ± 0 QCD events: 0/0 in the table.
        let off = PAPER.replace(
            "hh = { centre = [125.0, 125.0]",
            "hh = { centre = [300.0, 125.0]",
        );
        let e = prepared(&off).unwrap_err().to_string();
        assert!(
            e.contains(
                "windows.hh (centre (300, 125), a = 15, b = 10 GeV) holds none of the QCD shape"
            ) && e.contains("[70, 170]²"),
            "{e}"
        );
    }

    #[test]
    fn toys_that_cannot_measure_the_yields_are_refused() {
        // A third of an event of each kind expected: no toy has enough events for two yields.
        let tiny = PAPER.replace("zz = 64.0\nqcd = 738.0", "zz = 0.3\nqcd = 0.3");
        let e = prepared(&tiny).unwrap().run(20, 1, &|| {}).unwrap_err();
        let e = e.to_string();
        assert!(
            e.contains(
                "toys: 20 of 20 toy fits did not converge (expected in the fit region: ZZ 0.294"
            ),
            "{e}"
        );
        // A tenth of a ZZ event: its fitted yield fluctuates around 0 (going negative), and
        // these 40 toys' mean is below 0, where std / mean is no uncertainty.
        let faint = PAPER.replace("zz = 64.0", "zz = 0.1");
        let e = prepared(&faint).unwrap().run(40, 3, &|| {}).unwrap_err();
        let e = e.to_string();
        assert!(
            e.contains("toys: the mean fitted ZZ yield in the ZZ window is -0.2")
                && e.contains("no relative spread"),
            "{e}"
        );
    }

    #[test]
    fn toys_are_the_same_on_one_and_two_threads() {
        let p = prepared(PAPER).unwrap();
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| p.run(200, 5, &|| {})).unwrap()
        };
        assert_eq!(on(1), on(2));
    }

    #[test]
    fn yields_counted_in_the_fit_region_are_the_toys_means() {
        let in_fit = PAPER.replace("qcd = 738.0", "qcd = 738.0\ncounted_in = \"fit\"");
        assert_eq!(prepared(&in_fit).unwrap().expected_in_fit(), [64.0, 738.0]);
        // In the square (the default), the masks take their share.
        let [zz, qcd] = prepared(PAPER).unwrap().expected_in_fit();
        assert!(zz < 64.0 && qcd < 738.0, "{zz}, {qcd}");
        let typo = PAPER.replace("qcd = 738.0", "qcd = 738.0\ncounted_in = \"fits\"");
        let e = prepared(&typo).unwrap_err().to_string();
        assert!(e.contains("study.toml") && e.contains("fits"), "{e}");
    }
}
