//! The samples file: one entry per process with its files, cross-section, branching ratio,
//! generated events and role, and the luminosity that turns them into per-event weights
//! w = σ·BR·L / N_gen.
//!
//! ```toml
//! luminosity_fb = 450          # default 450 fb⁻¹ (the paper's HL-LHC-like data set)
//!
//! [[sample]]
//! name = "hh4b"
//! files = ["out/hh4b/*.parquet"]   # globs or directories, relative to this file
//! xsec_pb = 0.03105
//! br = 0.3392
//! n_gen = 100000               # or sum_weights = ... with event_weight = "genWeight"
//! kind = "signal"
//! colour = "#d62728"
//! ```

use crate::error::{Result, YieldsError};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The default integrated luminosity in fb⁻¹.
pub const DEFAULT_LUMINOSITY_FB: f64 = 450.0;

/// Whether a sample is summed into the signal or the background.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SampleKind {
    /// Summed into s.
    Signal,
    /// Summed into b.
    Background,
}

/// One process as written in the samples file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sample {
    /// Process name: the `process` value of its events (letters, digits, `_`).
    pub name: String,
    /// Parquet files: globs or directories, relative to the samples file.
    pub files: Vec<String>,
    /// Cross-section in pb.
    pub xsec_pb: f64,
    /// Branching ratio applied on top of the cross-section.
    #[serde(default = "one")]
    pub br: f64,
    /// Number of generated events (before any selection).
    #[serde(default)]
    pub n_gen: Option<f64>,
    /// Sum of generator weights, with `event_weight` naming the per-event weight column.
    #[serde(default)]
    pub sum_weights: Option<f64>,
    /// Column holding each event's generator weight (multiplies the sample weight).
    #[serde(default)]
    pub event_weight: Option<String>,
    /// Signal or background.
    pub kind: SampleKind,
    /// Plot colour (`#rrggbb`); the categorical palette when omitted.
    #[serde(default)]
    pub colour: Option<String>,
}

fn one() -> f64 {
    1.0
}

impl Sample {
    /// The weight of one event (or of one unit of generator weight): σ·BR·L / N_gen, with
    /// σ in pb and L in fb⁻¹ (1 fb⁻¹ = 1000 pb⁻¹).
    pub fn weight(&self, luminosity_fb: f64) -> f64 {
        let normalisation = self.n_gen.or(self.sum_weights).unwrap_or(f64::NAN);
        self.xsec_pb * self.br * luminosity_fb * 1000.0 / normalisation
    }

    fn check(&self) -> std::result::Result<(), String> {
        if self.name.is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            return Err("name uses letters, digits and '_' only".into());
        }
        if self.files.is_empty() {
            return Err("files is empty".into());
        }
        positive("xsec_pb", self.xsec_pb)?;
        positive("br", self.br)?;
        if self.br > 1.0 {
            return Err(format!("br = {} is above 1", self.br));
        }
        match (self.n_gen, self.sum_weights, &self.event_weight) {
            (Some(n), None, None) => positive("n_gen", n),
            (None, Some(w), Some(_)) => positive("sum_weights", w),
            (None, Some(_), None) => {
                Err("sum_weights needs event_weight (the per-event weight column)".into())
            }
            (Some(_), None, Some(_)) => Err(
                "event_weight goes with sum_weights (the sum of that column before any cut), not n_gen"
                    .into(),
            ),
            (Some(_), Some(_), _) => Err("give n_gen or sum_weights, not both".into()),
            (None, None, _) => Err("missing n_gen (number of generated events)".into()),
        }?;
        if let Some(c) = &self.colour {
            parse_colour(c)?;
        }
        Ok(())
    }

    /// The colour as (r, g, b), if one is given.
    pub fn rgb(&self) -> Option<(u8, u8, u8)> {
        self.colour.as_deref().and_then(|c| parse_colour(c).ok())
    }
}

fn positive(what: &str, v: f64) -> std::result::Result<(), String> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(format!("{what} = {v} must be a positive number"))
    }
}

fn parse_colour(c: &str) -> std::result::Result<(u8, u8, u8), String> {
    let hex = c
        .strip_prefix('#')
        .filter(|h| h.len() == 6)
        .ok_or_else(|| format!("colour '{c}' is not #rrggbb"))?;
    let byte = |i: usize| {
        u8::from_str_radix(&hex[i..i + 2], 16).map_err(|_| format!("colour '{c}' is not #rrggbb"))
    };
    Ok((byte(0)?, byte(2)?, byte(4)?))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SamplesFile {
    #[serde(default)]
    luminosity_fb: Option<f64>,
    #[serde(default)]
    sample: Vec<Sample>,
}

/// Every sample of an analysis with the luminosity, files resolved against the file's folder.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleSet {
    /// Integrated luminosity in fb⁻¹.
    pub luminosity_fb: f64,
    /// The samples in the order written.
    pub samples: Vec<Sample>,
    /// The folder relative file patterns are resolved against.
    pub base: PathBuf,
    /// The job's output directory, which `{out}` in a file pattern stands for.
    pub job_out: Option<PathBuf>,
    origin: String,
}

impl SampleSet {
    /// Reads and checks a samples file.
    pub fn from_path(path: &Path) -> Result<SampleSet> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| YieldsError::Samples {
            file: origin.clone(),
            message: format!("cannot read: {e}"),
        })?;
        let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        SampleSet::from_toml_str(&text, &origin, base)
    }

    /// Parses samples from TOML text; `origin` names it in errors, `base` resolves its files.
    pub fn from_toml_str(text: &str, origin: &str, base: PathBuf) -> Result<SampleSet> {
        let fail = |message: String| YieldsError::Samples {
            file: origin.to_string(),
            message,
        };
        let file: SamplesFile =
            toml::from_str(text).map_err(|e| fail(e.to_string().trim().to_string()))?;
        let luminosity_fb = file.luminosity_fb.unwrap_or(DEFAULT_LUMINOSITY_FB);
        positive("luminosity_fb", luminosity_fb).map_err(fail)?;
        if file.sample.is_empty() {
            return Err(fail("no [[sample]] entries".into()));
        }
        let mut errors = Vec::new();
        for (i, s) in file.sample.iter().enumerate() {
            if let Err(m) = s.check() {
                errors.push(format!("sample '{}': {m}", s.name));
            }
            if file.sample[..i].iter().any(|t| t.name == s.name) {
                errors.push(format!("sample '{}' is listed twice", s.name));
            }
        }
        if !errors.is_empty() {
            return Err(fail(errors.join("; ")));
        }
        Ok(SampleSet {
            luminosity_fb,
            samples: file.sample,
            base,
            job_out: None,
            origin: origin.to_string(),
        })
    }

    /// Where the set was read from (for messages).
    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// The sample called `name`.
    pub fn get(&self, name: &str) -> Option<&Sample> {
        self.samples.iter().find(|s| s.name == name)
    }

    /// The same set read for a job whose outputs are in `out_dir` (`{out}` in file patterns).
    pub fn in_job(mut self, out_dir: &Path) -> SampleSet {
        self.job_out = Some(out_dir.to_path_buf());
        self
    }

    /// A sample's file patterns, `{out}` replaced by the job's output directory, relative ones
    /// resolved against the samples file's folder.
    pub fn patterns(&self, sample: &Sample) -> Result<Vec<String>> {
        sample
            .files
            .iter()
            .map(|f| {
                let f = match (&self.job_out, f.contains("{out}")) {
                    (Some(out), true) => f.replace("{out}", &out.display().to_string()),
                    (None, true) => {
                        return Err(YieldsError::Samples {
                            file: self.origin.clone(),
                            message: format!(
                                "sample '{}': '{f}' names a job's output directory ({{out}}), \
                                 which only the job's [analysis] section knows",
                                sample.name
                            ),
                        });
                    }
                    (_, false) => f.clone(),
                };
                Ok(if Path::new(&f).is_absolute() {
                    f
                } else {
                    self.base.join(f).display().to_string()
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<SampleSet> {
        SampleSet::from_toml_str(text, "samples.toml", PathBuf::from("/data"))
    }

    #[test]
    fn out_stands_for_the_jobs_output_directory() {
        let text = "[[sample]]\nname = 'qcd'\nfiles = ['{out}/ntuple/qcd.parquet']\n\
                    xsec_pb = 1.0\nn_gen = 10\nkind = 'background'";
        let set = parse(text).unwrap();
        let e = set.patterns(&set.samples[0]).unwrap_err().to_string();
        assert!(
            e.contains("sample 'qcd': '{out}/ntuple/qcd.parquet' names a job's output"),
            "{e}"
        );
        let set = set.in_job(Path::new("/runs/jetfree"));
        assert_eq!(
            set.patterns(&set.samples[0]).unwrap(),
            ["/runs/jetfree/ntuple/qcd.parquet"]
        );
    }

    #[test]
    fn weight_is_xsec_br_lumi_over_ngen() {
        let set = parse(
            r##"
            [[sample]]
            name = "hh4b"
            files = ["hh4b/*.parquet"]
            xsec_pb = 0.031
            br = 0.34
            n_gen = 1000
            kind = "signal"
            colour = "#d62728"
            "##,
        )
        .unwrap();
        assert_eq!(set.luminosity_fb, 450.0);
        let s = set.get("hh4b").unwrap();
        // 0.031 pb × 0.34 × 450 000 pb⁻¹ / 1000 events.
        assert!((s.weight(set.luminosity_fb) - 0.031 * 0.34 * 450.0).abs() < 1e-12);
        assert_eq!(s.rgb(), Some((214, 39, 40)));
        assert_eq!(set.patterns(s).unwrap(), ["/data/hh4b/*.parquet"]);
    }

    #[test]
    fn every_mistake_is_reported_with_the_sample_name() {
        let err = parse(
            r#"
            luminosity_fb = 3000
            [[sample]]
            name = "qcd"
            files = ["q.parquet"]
            xsec_pb = -1
            kind = "background"
            [[sample]]
            name = "qcd"
            files = ["q2.parquet"]
            xsec_pb = 1
            n_gen = 10
            sum_weights = 10
            kind = "background"
            "#,
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("samples.toml"), "{err}");
        assert!(err.contains("xsec_pb = -1"), "{err}");
        assert!(err.contains("listed twice"), "{err}");
        assert!(err.contains("not both"), "{err}");
    }

    #[test]
    fn unknown_keys_and_bad_kinds_are_errors() {
        let typo = parse("[[sample]]\nname='a'\nfiles=['a']\nxsec=1\nn_gen=1\nkind='signal'\n")
            .unwrap_err();
        assert!(typo.to_string().contains("unknown field `xsec`"), "{typo}");
        let kind = parse("[[sample]]\nname='a'\nfiles=['a']\nxsec_pb=1\nn_gen=1\nkind='sig'\n")
            .unwrap_err();
        assert!(kind.to_string().contains("unknown variant"), "{kind}");
        assert!(parse("luminosity_fb = 0\n[[sample]]\nname='a'\nfiles=['a']\nxsec_pb=1\nn_gen=1\nkind='signal'\n").is_err());
    }

    #[test]
    fn generator_weights_need_their_column() {
        let set = parse(
            "[[sample]]\nname='a'\nfiles=['a']\nxsec_pb=2\nsum_weights=4\nevent_weight='genWeight'\nkind='signal'\n",
        )
        .unwrap();
        assert!((set.samples[0].weight(450.0) - 2.0 * 450_000.0 / 4.0).abs() < 1e-9);
        assert!(
            parse("[[sample]]\nname='a'\nfiles=['a']\nxsec_pb=2\nsum_weights=4\nkind='signal'\n")
                .is_err()
        );
    }
}
