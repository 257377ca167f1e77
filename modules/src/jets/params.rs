//! Parameters shared by the clustering producers (`AntiKt`, `CambridgeAachen`, `Kt`).

use hh4b_framework::ModuleError;
use hh4b_jets::{SoftDrop, Trimming};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

fn default_px() -> String {
    "part_px".into()
}
fn default_py() -> String {
    "part_py".into()
}
fn default_pz() -> String {
    "part_pz".into()
}
fn default_energy() -> String {
    "part_energy".into()
}
fn default_bhadron_prefix() -> String {
    "gen_bhadron_".into()
}

/// Parameters of a clustering producer.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JetParams {
    /// Jet radius R (0.4 for AK4, 0.8 for AK8).
    pub radius: f64,
    /// Keep jets with pT >= pt_min (GeV), applied after the clustering (FastJet's inclusive_jets).
    #[serde(default)]
    pub pt_min: f64,
    /// If set, keep only jets with |η| < eta_max (after clustering and the pT cut).
    #[serde(default)]
    pub eta_max: Option<f64>,
    /// Particle px column (List<Float32>).
    #[serde(default = "default_px")]
    pub px: String,
    /// Particle py column (List<Float32>).
    #[serde(default = "default_py")]
    pub py: String,
    /// Particle pz column (List<Float32>).
    #[serde(default = "default_pz")]
    pub pz: String,
    /// Particle energy column (List<Float32>).
    #[serde(default = "default_energy")]
    pub energy: String,
    /// If set, also produce `sd_mass`: the soft-drop groomed mass (C/A reclustering, grooming mode).
    #[serde(default)]
    pub soft_drop: Option<SoftDropParams>,
    /// If set, also produce `trimmed_mass`: the mass after trimming.
    #[serde(default)]
    pub trimming: Option<TrimmingParams>,
    /// Also produce `hadron_flavour` (Int32 per jet): 5 if a B-hadron ghost clusters into the
    /// jet, else 0 (ghost matching, see the module docs).
    #[serde(default)]
    pub hadron_flavour: bool,
    /// Prefix of the B-hadron truth columns read for `hadron_flavour`: PREFIX{px,py,pz,energy}.
    #[serde(default = "default_bhadron_prefix")]
    pub bhadron_prefix: String,
}

/// Soft-drop parameters (the paper: β = 0, z_cut = 0.1, R0 = 0.8).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SoftDropParams {
    /// Angular exponent β.
    pub beta: f64,
    /// Symmetry cut z_cut.
    pub z_cut: f64,
    /// Angular normalisation R0.
    pub r0: f64,
}

/// Trimming parameters (the paper: kt subjets R = 0.2, 3% of the jet pT).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrimmingParams {
    /// Subjet radius (kt algorithm).
    pub r_sub: f64,
    /// Minimum subjet pT as a fraction of the jet pT.
    pub pt_fraction: f64,
}

impl JetParams {
    /// Checks what the clustering library does not (cuts and substructure settings).
    pub(crate) fn validate(&self) -> Result<(), ModuleError> {
        let bad = |what: &str, v: f64| ModuleError::config(format!("{what} = {v} is not allowed"));
        if !(self.pt_min.is_finite() && self.pt_min >= 0.0) {
            return Err(bad("pt_min", self.pt_min));
        }
        if let Some(eta) = self.eta_max
            && (eta.is_nan() || eta <= 0.0)
        {
            return Err(bad("eta_max", eta));
        }
        if let Some(sd) = self.soft_drop {
            if !(sd.beta.is_finite() && sd.beta >= 0.0) {
                return Err(bad("soft_drop.beta", sd.beta));
            }
            if !(sd.z_cut.is_finite() && (0.0..1.0).contains(&sd.z_cut)) {
                return Err(bad("soft_drop.z_cut", sd.z_cut));
            }
            if !(sd.r0.is_finite() && sd.r0 > 0.0) {
                return Err(bad("soft_drop.r0", sd.r0));
            }
        }
        if let Some(t) = self.trimming {
            if !(t.r_sub.is_finite() && t.r_sub > 0.0) {
                return Err(bad("trimming.r_sub", t.r_sub));
            }
            if !(t.pt_fraction.is_finite() && (0.0..=1.0).contains(&t.pt_fraction)) {
                return Err(bad("trimming.pt_fraction", t.pt_fraction));
            }
        }
        Ok(())
    }

    /// The soft-drop groomer, if asked for.
    pub(crate) fn soft_drop(&self) -> Option<SoftDrop> {
        self.soft_drop.map(|s| SoftDrop {
            beta: s.beta,
            z_cut: s.z_cut,
            r0: s.r0,
        })
    }

    /// The trimmer, if asked for.
    pub(crate) fn trimming(&self) -> Option<Trimming> {
        self.trimming.map(|t| Trimming {
            r_sub: t.r_sub,
            pt_fraction: t.pt_fraction,
        })
    }

    /// The four B-hadron columns (px, py, pz, energy).
    pub(crate) fn bhadron_columns(&self) -> [String; 4] {
        ["px", "py", "pz", "energy"].map(|c| format!("{}{c}", self.bhadron_prefix))
    }
}
