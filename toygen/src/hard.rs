//! The hard process of each physics process: resonances and the partons they decay into, or
//! the QCD 2 -> 2 scatter; then extra radiation and gluon splitting.

use crate::constants::*;
use crate::event::Event;
use crate::kinematics::{FourVec, two_body_decay};
use crate::process::Process;
use crate::sampling::EventRng;

/// PDG id of the gluon.
pub const GLUON: i32 = 21;
/// PDG id of the b quark.
pub const B_QUARK: i32 = 5;
/// PDG id of the c quark.
pub const C_QUARK: i32 = 4;

/// Mass of a parton of the given PDG id in the toy's kinematics.
pub fn parton_mass(pdg: i32) -> f64 {
    match pdg.abs() {
        B_QUARK => M_B_QUARK,
        C_QUARK => M_C_QUARK,
        _ => 0.0,
    }
}

/// What a resonant process produces.
enum Pair {
    /// Two bosons of these masses, each decaying to b bbar, from a system of `system_mass`.
    Bosons { masses: [f64; 2], system_mass: f64 },
    /// A top pair.
    Tops,
}

/// The resonant pair of `process`, None for QCD.
fn resonant_pair(process: Process, rng: &mut EventRng) -> Option<Pair> {
    let bosons = |rng: &mut EventRng, masses: [f64; 2], theta: f64| Pair::Bosons {
        masses,
        system_mass: masses[0] + masses[1] + rng.gamma_int(2, theta),
    };
    Some(match process {
        Process::Hh4b => bosons(rng, [M_HIGGS, M_HIGGS], THETA_MPAIR_HH),
        Process::H1h2 => {
            let masses = [grid_mass(rng), grid_mass(rng)];
            let system_mass = h3_mass(rng, masses[0] + masses[1]);
            Pair::Bosons {
                masses,
                system_mass,
            }
        }
        Process::Zz4b => {
            let masses = [z_mass(rng), z_mass(rng)];
            bosons(rng, masses, THETA_MPAIR_ZZ)
        }
        Process::Zh4b => {
            let masses = [z_mass(rng), M_HIGGS];
            bosons(rng, masses, THETA_MPAIR_ZH)
        }
        Process::Ttbar => Pair::Tops,
        Process::Qcd => return None,
    })
}

/// Fills the event's resonances and partons for `process`: the hard partons first, then the
/// extra radiation, whose recoil the hard system takes up.
pub fn generate(process: Process, rng: &mut EventRng, ev: &mut Event) {
    let radiation = match resonant_pair(process, rng) {
        None => qcd(rng, ev),
        Some(pair) => {
            let n = rng.poisson(ISR_MEAN);
            let isr = Radiation::sample(rng, n, ISR_PT_MAX);
            let system_pt = [0, 1].map(|k| -isr.recoil[k] + SIGMA_SOFT_RECOIL * rng.normal());
            match pair {
                Pair::Bosons {
                    masses,
                    system_mass,
                } => decay_pair_to_bb(rng, ev, masses, system_mass, system_pt),
                Pair::Tops => ttbar(rng, ev, system_pt),
            }
            isr
        }
    };
    for (p, pdg) in radiation.partons {
        ev.add_parton(p, pdg, -1);
    }
    split_gluons(rng, ev);
}

/// One mass of the h1 / h2 grid, uniform over 40, 45, ..., 200 GeV.
fn grid_mass(rng: &mut EventRng) -> f64 {
    let steps = ((H1H2_MASS_MAX - H1H2_MASS_MIN) / H1H2_MASS_STEP).round() as u32;
    H1H2_MASS_MIN + H1H2_MASS_STEP * f64::from(rng.integer_to(steps))
}

/// The paper's two-regime h3 mass for S = m_h1 + m_h2: uniform on [S, 1.6 S], then a density
/// halving every 0.4 S, continuous at 1.6 S. The regimes' weights follow from continuity:
/// 0.6 S for the uniform part against 0.4 S / ln 2 for the exponential tail.
fn h3_mass(rng: &mut EventRng, s: f64) -> f64 {
    let uniform_width = H3_UNIFORM_UPPER - 1.0;
    let tail_scale = H3_HALVING_SCALE / std::f64::consts::LN_2;
    if rng.chance(uniform_width / (uniform_width + tail_scale)) {
        s * rng.uniform_in(1.0, H3_UNIFORM_UPPER)
    } else {
        s * (H3_UNIFORM_UPPER + tail_scale * rng.exp1())
    }
}

/// A Z boson mass from its Breit-Wigner line.
fn z_mass(rng: &mut EventRng) -> f64 {
    rng.breit_wigner(M_Z, GAMMA_Z, BW_CUT_WIDTHS)
}

/// Produces a system of mass `system_mass` and transverse momentum `pt`, decays it
/// isotropically into two resonances of the given masses, and each of those into b bbar.
fn decay_pair_to_bb(
    rng: &mut EventRng,
    ev: &mut Event,
    masses: [f64; 2],
    system_mass: f64,
    pt: [f64; 2],
) {
    let system = produce_system(rng, system_mass, pt);
    let bosons = two_body_decay(system, masses[0], masses[1], rng.isotropic());
    for boson in bosons {
        let mother = push_resonance(ev, boson);
        let quarks = two_body_decay(boson, M_B_QUARK, M_B_QUARK, rng.isotropic());
        ev.add_parton(quarks[0], B_QUARK, mother);
        ev.add_parton(quarks[1], -B_QUARK, mother);
    }
}

/// Records a resonance and returns its index (the `mother` of its partons).
fn push_resonance(ev: &mut Event, p: FourVec) -> i32 {
    ev.resonances.push(p);
    ev.resonances.len() as i32 - 1
}

/// A produced system of mass m with the given transverse momentum and a Gaussian rapidity.
fn produce_system(rng: &mut EventRng, m: f64, pt: [f64; 2]) -> FourVec {
    let y = rng.truncated_normal(SIGMA_SYSTEM_Y, MAX_SYSTEM_Y);
    let mt = (pt[0] * pt[0] + pt[1] * pt[1] + m * m).sqrt();
    FourVec::new(pt[0], pt[1], mt * y.sinh(), mt * y.cosh())
}

/// All-hadronic ttbar with the given system pT: each top -> b W, W -> u dbar or c sbar
/// (charge-conjugated for tbar).
fn ttbar(rng: &mut EventRng, ev: &mut Event, pt: [f64; 2]) {
    let masses = [top_mass(rng), top_mass(rng)];
    let pair = masses[0] + masses[1] + rng.gamma_int(2, THETA_MPAIR_TT);
    let system = produce_system(rng, pair, pt);
    let tops = two_body_decay(system, masses[0], masses[1], rng.isotropic());
    for (top, sign) in tops.into_iter().zip([1, -1]) {
        let mother = push_resonance(ev, top);
        let m_w = rng.breit_wigner(M_W, GAMMA_W, BW_CUT_WIDTHS);
        let [b, w] = two_body_decay(top, M_B_QUARK, m_w, rng.isotropic());
        ev.add_parton(b, sign * B_QUARK, mother);
        // W+ -> u dbar or c sbar; W- -> the charge conjugates.
        let (up, down) = if rng.chance(0.5) {
            (2, 1)
        } else {
            (C_QUARK, 3)
        };
        let [q, qbar] = two_body_decay(w, parton_mass(up), parton_mass(down), rng.isotropic());
        ev.add_parton(q, sign * up, mother);
        ev.add_parton(qbar, -sign * down, mother);
    }
}

/// A top mass from its Breit-Wigner line (the +-10 width cut keeps it above m_b + m_W).
fn top_mass(rng: &mut EventRng) -> f64 {
    rng.breit_wigner(M_TOP, GAMMA_TOP, BW_CUT_WIDTHS)
}

/// QCD 2 -> 2: the scatter's pT falls as a power law above the threshold, the two partons are
/// back to back with their own rapidities, and they share the recoil of 0..=3 extra partons.
fn qcd(rng: &mut EventRng, ev: &mut Event) -> Radiation {
    let pt = rng.power_law(QCD_PT_MIN, QCD_PT_INDEX);
    let n = rng.integer_to(QCD_MAX_EXTRA);
    let extra = Radiation::sample(rng, n, QCD_EXTRA_PT_FRACTION * pt);
    let (sin, cos) = rng.phi().sin_cos();
    for sign in [1.0, -1.0] {
        let pdg = qcd_flavour(rng);
        let y = rng.normal() * SIGMA_QCD_Y;
        let px = sign * pt * cos - 0.5 * extra.recoil[0];
        let py = sign * pt * sin - 0.5 * extra.recoil[1];
        let pt_i = (px * px + py * py).sqrt();
        let p = FourVec::from_p_m([px, py, pt_i * y.sinh()], parton_mass(pdg));
        ev.add_parton(p, pdg, -1);
    }
    extra
}

/// Flavour of a hard QCD parton.
fn qcd_flavour(rng: &mut EventRng) -> i32 {
    let u = rng.uniform();
    if u < QCD_P_GLUON {
        GLUON
    } else if u < QCD_P_GLUON + QCD_P_B {
        signed(rng, B_QUARK)
    } else if u < QCD_P_GLUON + QCD_P_B + QCD_P_C {
        signed(rng, C_QUARK)
    } else {
        light_quark(rng)
    }
}

/// A u, d or s quark or antiquark.
fn light_quark(rng: &mut EventRng) -> i32 {
    let q = 1 + rng.integer_to(2) as i32;
    signed(rng, q)
}

/// The id or its antiparticle, with equal probability.
fn signed(rng: &mut EventRng, pdg: i32) -> i32 {
    if rng.chance(0.5) { pdg } else { -pdg }
}

/// Extra radiated partons, drawn before the hard process so that it can take up their recoil.
struct Radiation {
    /// (four-momentum, PDG id) of each.
    partons: Vec<(FourVec, i32)>,
    /// Their summed transverse momentum (px, py).
    recoil: [f64; 2],
}

impl Radiation {
    /// n partons: pT log-uniform between EXTRA_PT_MIN and `pt_max`, Gaussian rapidity,
    /// uniform azimuth; mostly gluons.
    fn sample(rng: &mut EventRng, n: u32, pt_max: f64) -> Self {
        let mut r = Radiation {
            partons: Vec::new(),
            recoil: [0.0; 2],
        };
        for _ in 0..n {
            let pt = rng.log_uniform(EXTRA_PT_MIN, pt_max);
            let pdg = if rng.chance(EXTRA_P_GLUON) {
                GLUON
            } else {
                light_quark(rng)
            };
            let y = rng.normal() * SIGMA_EXTRA_Y;
            let p = FourVec::from_pt_y_phi_m(pt, y, rng.phi(), 0.0);
            r.recoil[0] += p.px;
            r.recoil[1] += p.py;
            r.partons.push((p, pdg));
        }
        r
    }
}

/// Each gluon splits to b bbar or c cbar with a few per cent probability: the gluon becomes a
/// virtual one of mass 2 m_q + Exp(mean) along its own direction and decays isotropically.
fn split_gluons(rng: &mut EventRng, ev: &mut Event) {
    let n = ev.partons.len();
    for i in 0..n {
        let g = ev.partons[i];
        if g.pdg != GLUON {
            continue;
        }
        let u = rng.uniform();
        let q = if u < P_GLUON_TO_BB {
            B_QUARK
        } else if u < P_GLUON_TO_BB + P_GLUON_TO_CC {
            C_QUARK
        } else {
            continue;
        };
        let m_q = parton_mass(q);
        let virtual_mass = 2.0 * m_q + SPLIT_MASS_MEAN * rng.exp1();
        let virtual_gluon = FourVec::from_p_m(g.p.p3(), virtual_mass);
        let [a, b] = two_body_decay(virtual_gluon, m_q, m_q, rng.isotropic());
        ev.partons[i].p = a;
        ev.partons[i].pdg = q;
        ev.add_parton(b, -q, g.mother);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn event(process: Process, n: u64) -> Event {
        let mut ev = Event::default();
        generate(process, &mut EventRng::new(3, process.index(), n), &mut ev);
        ev
    }

    #[test]
    fn signal_bosons_decay_to_b_pairs_that_keep_their_mass() {
        for process in [Process::Hh4b, Process::H1h2, Process::Zz4b, Process::Zh4b] {
            for n in 0..200 {
                let ev = event(process, n);
                assert_eq!(ev.resonances.len(), 2);
                for (r, boson) in ev.resonances.iter().enumerate() {
                    let daughters: Vec<_> =
                        ev.partons.iter().filter(|p| p.mother == r as i32).collect();
                    assert_eq!(daughters.len(), 2);
                    assert!(daughters.iter().all(|p| p.pdg.abs() == B_QUARK));
                    let m = (daughters[0].p + daughters[1].p).m();
                    assert!((m - boson.m()).abs() < 1e-6 * boson.m());
                }
            }
        }
    }

    #[test]
    fn h1h2_masses_are_on_the_grid_and_h3_follows_the_two_regimes() {
        let (mut uniform, mut total, mut beyond_2s) = (0, 0, 0);
        for n in 0..4000 {
            let ev = event(Process::H1h2, n);
            let (a, b) = (ev.resonances[0].m(), ev.resonances[1].m());
            for m in [a, b] {
                let k = (m - 40.0) / 5.0;
                assert!((k - k.round()).abs() < 1e-6 && (40.0 - 1e-6..=200.0 + 1e-6).contains(&m));
            }
            let s = a + b;
            let h3 = (ev.resonances[0] + ev.resonances[1]).m();
            assert!(h3 >= s - 1e-6);
            total += 1;
            uniform += usize::from(h3 <= 1.6 * s);
            beyond_2s += usize::from(h3 > 2.0 * s);
        }
        // Uniform share 0.6 / (0.6 + 0.4 / ln 2) = 0.510; beyond 2 S: 0.490 * 2^-1 = 0.245.
        let f = |k: usize| k as f64 / total as f64;
        assert!((f(uniform) - 0.510).abs() < 0.03, "{}", f(uniform));
        assert!((f(beyond_2s) - 0.245).abs() < 0.03, "{}", f(beyond_2s));
    }

    #[test]
    fn ttbar_tops_have_three_partons_each() {
        for n in 0..100 {
            let ev = event(Process::Ttbar, n);
            for r in 0..2 {
                let d: Vec<_> = ev.partons.iter().filter(|p| p.mother == r).collect();
                assert_eq!(d.len(), 3);
                let m = d.iter().fold(FourVec::default(), |s, p| s + p.p).m();
                assert!((m - ev.resonances[r as usize].m()).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn qcd_leading_parton_is_above_threshold_and_mostly_light() {
        let (mut b_partons, mut partons, mut above) = (0, 0, 0);
        for n in 0..2000 {
            let ev = event(Process::Qcd, n);
            assert!(ev.partons.len() >= 2 && ev.resonances.is_empty());
            // Only a gluon split can take the leading parton below the threshold.
            let lead = ev.partons.iter().map(|p| p.p.pt()).fold(0.0, f64::max);
            above += usize::from(lead >= QCD_PT_MIN);
            partons += ev.partons.len();
            b_partons += ev.partons.iter().filter(|p| p.pdg.abs() == B_QUARK).count();
        }
        let share = b_partons as f64 / partons as f64;
        assert!(share > 0.005 && share < 0.08, "{share}");
        assert!(above > 1900, "{above}");
    }
}
