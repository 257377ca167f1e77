//! Every physics constant of the toy, in one place. Units: GeV, mm, natural units (c = 1).
//!
//! `docs/TOY_GENERATOR.md` explains where each number comes from; change them here only.

// ---- Particle masses and widths (PDG) ----

/// Higgs boson mass; its 4 MeV width is neglected.
pub const M_HIGGS: f64 = 125.0;
/// Z boson mass.
pub const M_Z: f64 = 91.19;
/// Z boson width.
pub const GAMMA_Z: f64 = 2.5;
/// W boson mass.
pub const M_W: f64 = 80.38;
/// W boson width.
pub const GAMMA_W: f64 = 2.09;
/// Top quark mass.
pub const M_TOP: f64 = 172.5;
/// Top quark width.
pub const GAMMA_TOP: f64 = 1.42;
/// Breit-Wigner lines are cut at this many widths from the pole (keeps masses physical).
pub const BW_CUT_WIDTHS: f64 = 10.0;
/// b-quark (pole) mass used for the parton kinematics.
pub const M_B_QUARK: f64 = 4.8;
/// c-quark mass used for the parton kinematics.
pub const M_C_QUARK: f64 = 1.5;

// ---- Production of the resonant systems (HH, h1h2, ZZ, ZH, ttbar) ----

/// Pair mass above threshold: m_pair = m1 + m2 + Gamma(k = 2, theta); theta for HH (mean 410 GeV,
/// peak 330 GeV, roughly the SM ggF spectrum).
pub const THETA_MPAIR_HH: f64 = 80.0;
/// Same for ZZ (q qbar -> ZZ peaks just above threshold).
pub const THETA_MPAIR_ZZ: f64 = 50.0;
/// Same for ZH.
pub const THETA_MPAIR_ZH: f64 = 60.0;
/// Same for ttbar (mean m_tt about 545 GeV).
pub const THETA_MPAIR_TT: f64 = 100.0;
/// h3 mass rule (paper, Supplementary Material): uniform on [S, U S], then exponential.
pub const H3_UNIFORM_UPPER: f64 = 1.6;
/// Scale of the exponential regime in units of S: density halves every 0.4 S.
pub const H3_HALVING_SCALE: f64 = 0.4;
/// h1 / h2 mass grid (GeV): lowest value.
pub const H1H2_MASS_MIN: f64 = 40.0;
/// h1 / h2 mass grid: highest value.
pub const H1H2_MASS_MAX: f64 = 200.0;
/// h1 / h2 mass grid: step.
pub const H1H2_MASS_STEP: f64 = 5.0;
/// The produced system balances the initial-state radiation; soft radiation below
/// EXTRA_PT_MIN adds a Gaussian transverse kick of this width per component.
pub const SIGMA_SOFT_RECOIL: f64 = 6.0;
/// Rapidity of the produced system: Gaussian width ...
pub const SIGMA_SYSTEM_Y: f64 = 1.2;
/// ... truncated at this |y|.
pub const MAX_SYSTEM_Y: f64 = 3.0;

// ---- QCD multijet hard scatter ----

/// Leading parton pT threshold of the 2 -> 2 scatter.
pub const QCD_PT_MIN: f64 = 75.0;
/// Power-law index n of dN/dpT ~ pT^-n above the threshold.
pub const QCD_PT_INDEX: f64 = 5.0;
/// Rapidity width of each hard parton (independent Gaussians).
pub const SIGMA_QCD_Y: f64 = 1.6;
/// Hard parton flavour probabilities: gluon, then b and c; the rest is u / d / s.
pub const QCD_P_GLUON: f64 = 0.60;
/// Probability that a hard QCD parton is a b quark (flavour excitation).
pub const QCD_P_B: f64 = 0.02;
/// Probability that a hard QCD parton is a c quark.
pub const QCD_P_C: f64 = 0.04;
/// Largest number of extra radiated partons in QCD events (uniform 0..=this).
pub const QCD_MAX_EXTRA: u32 = 3;
/// Extra QCD partons have pT up to this fraction of the leading parton's pT.
pub const QCD_EXTRA_PT_FRACTION: f64 = 0.8;

// ---- the partons a generator-level filter counts (`Generator::parton_pts`) ----

/// Smallest parton pT counted (GeV): the 4j trigger's jets are above 30 GeV.
pub const PARTON_HT_PT_MIN: f64 = 20.0;
/// Largest parton |eta| counted: the trigger's jets are within 2.5, and a jet can land up to
/// its radius 0.4 away from its parton.
pub const PARTON_HT_ABS_ETA_MAX: f64 = 3.0;

// ---- Extra radiation (all processes) ----

/// Mean number of initial-state radiation partons in resonant processes (Poisson).
pub const ISR_MEAN: f64 = 1.0;
/// Upper pT of initial-state radiation in resonant processes.
pub const ISR_PT_MAX: f64 = 120.0;
/// Lower pT of any extra radiated parton; pT is log-uniform above (dN/dpT ~ 1/pT).
pub const EXTRA_PT_MIN: f64 = 10.0;
/// Rapidity width of extra radiated partons.
pub const SIGMA_EXTRA_Y: f64 = 2.0;
/// Probability that an extra radiated parton is a gluon (else u / d / s).
pub const EXTRA_P_GLUON: f64 = 0.8;
/// Probability that a gluon splits to b bbar.
pub const P_GLUON_TO_BB: f64 = 0.03;
/// Probability that a gluon splits to c cbar.
pub const P_GLUON_TO_CC: f64 = 0.04;
/// Mass of the splitting gluon above 2 m_q: exponential with this mean.
pub const SPLIT_MASS_MEAN: f64 = 6.0;

// ---- Fragmentation ----

/// Mean hadron multiplicity of a quark: A * (E / GeV)^POWER.
pub const MULT_A: f64 = 3.6;
/// Power of the multiplicity growth with energy.
pub const MULT_POWER: f64 = 0.42;
/// Gluons fragment into more particles than quarks by this factor (C_A / C_F softened).
pub const MULT_GLUON_FACTOR: f64 = 1.4;
/// Width of each Gaussian component of a hadron's momentum transverse to the parton axis
/// (mean |kT| = 1.25 sigma = 0.56 GeV; Pythia's string alone gives 0.33 per component, the
/// shower widens it).
pub const KT_SIGMA: f64 = 0.45;
/// Species fractions of hadrons and photons from fragmentation (cumulative order: pi+-, K+-,
/// p / pbar, photon, neutral hadron).
pub const FRAC_PION: f64 = 0.42;
/// K+- fraction.
pub const FRAC_KAON: f64 = 0.09;
/// Proton / antiproton fraction.
pub const FRAC_PROTON: f64 = 0.04;
/// Photon fraction (from pi0 -> gamma gamma).
pub const FRAC_PHOTON: f64 = 0.33;
/// K_S fraction (they fly and decay; about one per hadronic Z decay at LEP).
pub const FRAC_KSHORT: f64 = 0.03;
// The remaining 0.09 are neutral hadrons (K_L, n), all written as pid 130.

/// Charged pion mass.
pub const M_PION: f64 = 0.13957;
/// Charged kaon mass.
pub const M_KAON: f64 = 0.49368;
/// Proton mass.
pub const M_PROTON: f64 = 0.93827;
/// K_L mass (stands for every neutral hadron).
pub const M_KLONG: f64 = 0.49761;
/// K_S mass.
pub const M_KSHORT: f64 = 0.49761;
/// Neutral pion mass.
pub const M_PI0: f64 = 0.13498;
/// K_S proper decay length c tau (mm).
pub const CTAU_KSHORT: f64 = 26.84;
/// K_S -> pi+ pi- branching fraction (the rest is pi0 pi0).
pub const KSHORT_TO_CHARGED: f64 = 0.692;
/// PDG id of the K_S.
pub const KSHORT_PID: i32 = 310;
/// Electron mass.
pub const M_ELECTRON: f64 = 0.000511;
/// Muon mass.
pub const M_MUON: f64 = 0.10566;

// ---- Heavy-flavour hadrons ----

/// B hadron mass (B0 / B+ average; Bs and Lambda_b are folded in).
pub const M_B_HADRON: f64 = 5.279;
/// B hadron proper decay length c tau.
pub const CTAU_B: f64 = 0.455;
/// B energy fraction z ~ Beta(a, b): a.
pub const Z_B_ALPHA: u32 = 8;
/// B energy fraction z ~ Beta(a, b): b (mean 0.73).
pub const Z_B_BETA: u32 = 3;
/// Charged tracks of a B decay: at least this many ...
pub const B_MIN_CHARGED: u32 = 2;
/// ... plus Poisson with this mean (total mean 5.3), ...
pub const B_EXTRA_CHARGED_MEAN: f64 = 3.3;
/// ... capped here.
pub const B_MAX_CHARGED: u32 = 9;
/// Mean number of photons from a B decay.
pub const B_PHOTON_MEAN: f64 = 1.5;
/// Mean number of neutral hadrons from a B decay.
pub const B_NEUTRAL_MEAN: f64 = 0.4;
/// Semileptonic branching fraction per lepton flavour (e, mu) of a B decay.
pub const B_SEMILEPTONIC: f64 = 0.105;
/// D hadron mass (D0 / D+ average).
pub const M_C_HADRON: f64 = 1.87;
/// D hadron c tau (between D0 0.123 mm and D+ 0.312 mm).
pub const CTAU_C: f64 = 0.20;
/// D energy fraction z ~ Beta(4, 3) (mean 0.57): a.
pub const Z_C_ALPHA: u32 = 4;
/// D energy fraction: b.
pub const Z_C_BETA: u32 = 3;
/// Charged tracks of a D decay: at least ...
pub const C_MIN_CHARGED: u32 = 1;
/// ... plus Poisson with this mean ...
pub const C_EXTRA_CHARGED_MEAN: f64 = 1.3;
/// ... capped here.
pub const C_MAX_CHARGED: u32 = 5;
/// Mean number of photons from a D decay.
pub const C_PHOTON_MEAN: f64 = 0.8;
/// Mean number of neutral hadrons from a D decay.
pub const C_NEUTRAL_MEAN: f64 = 0.3;
/// Semileptonic branching fraction per lepton flavour of a D decay.
pub const C_SEMILEPTONIC: f64 = 0.08;
/// Mean momentum of a decay product in the heavy hadron rest frame before the phase-space fit.
pub const DECAY_P_MEAN: f64 = 1.0;

// ---- Soft remnant (underlying event and pileup after PUPPI) ----

/// Mean number of soft particles (Poisson).
pub const SOFT_MEAN: f64 = 70.0;
/// Soft particle pT: this minimum ...
pub const SOFT_PT_MIN: f64 = 0.2;
/// ... plus an exponential with this mean.
pub const SOFT_PT_MEAN: f64 = 0.7;
/// Soft particles are uniform in |eta| below this.
pub const SOFT_ETA_MAX: f64 = 4.5;

// ---- Detector (Delphes-like) ----

/// Particles beyond this |eta| are not reconstructed.
pub const ETA_MAX: f64 = 5.0;
/// Tracker acceptance: charged particles beyond it are seen by the calorimeters only.
pub const TRACKER_ETA_MAX: f64 = 2.5;
/// Radius of the tracker volume (mm, Delphes CMS card): charged particles born outside it
/// leave no track.
pub const TRACKER_RADIUS: f64 = 1290.0;
/// Half-length of the tracker volume (mm).
pub const TRACKER_HALF_LENGTH: f64 = 3000.0;
/// Forward calorimeter (HF) starts here; it measures photons as hadrons.
pub const HF_ETA_MIN: f64 = 3.0;
/// Track momentum resolution: constant term ...
pub const TRACK_RES_CONST: f64 = 0.01;
/// ... and term proportional to pT (per GeV).
pub const TRACK_RES_PT: f64 = 1.5e-4;
/// ECAL energy resolution: constant term ...
pub const ECAL_RES_CONST: f64 = 0.008;
/// ... and stochastic term (GeV^1/2).
pub const ECAL_RES_STOCH: f64 = 0.11;
/// HCAL energy resolution: constant term ...
pub const HCAL_RES_CONST: f64 = 0.05;
/// ... and stochastic term (GeV^1/2).
pub const HCAL_RES_STOCH: f64 = 1.0;
/// HF energy resolution: constant term ...
pub const HF_RES_CONST: f64 = 0.10;
/// ... and stochastic term (GeV^1/2).
pub const HF_RES_STOCH: f64 = 1.8;
/// Transverse impact parameter resolution: constant term (mm) ...
pub const D0_RES_CONST: f64 = 0.015;
/// ... and multiple-scattering term (mm GeV), times sqrt(cosh eta) / pT.
pub const D0_RES_MS: f64 = 0.085;
/// Longitudinal impact parameter resolution: constant term (mm) ...
pub const DZ_RES_CONST: f64 = 0.025;
/// ... and multiple-scattering term (mm GeV), times cosh(eta)^1.5 / pT.
pub const DZ_RES_MS: f64 = 0.10;

// ---- Truth defaults ----

/// gen_higgs{1,2}_* and gen_dihiggs_mass for events without the bosons (qcd, ttbar): outside
/// the label grid [40, 200] so the paper's label maps them to classes 136 / 137, and above -1
/// so the paper's `gen_dihiggs_mass > -1` training selection keeps them.
pub const NO_BOSON: f64 = 0.0;
