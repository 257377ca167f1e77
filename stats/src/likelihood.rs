//! The single-count Poisson likelihood of the κλ fit, with normalisation nuisances on signal
//! and background (appendix "Likelihood scan configuration" of the paper).
//!
//! μ(κλ, θ) = s(κλ) R_s(θ) + b R_b(θ), each nuisance with a unit Gaussian constraint, and
//! q(κλ, θ) = −2 ln L = 2[μ − n + n ln(n/μ)] + Σ θ² (normalised to the saturated model, so
//! q ≥ 0). The profile q(κλ) = min_θ q(κλ, θ). How R depends on θ and whether signal and
//! background share one nuisance is a [`NuisanceTreatment`]; the default is the one that
//! reproduces the paper's intervals (see docs/STATISTICS.md for all variants tried).

use crate::error::{Result, StatsError, non_negative, positive};
use crate::kappa::{Couplings, SignalModel};
use crate::minimise::minimise;
use crate::yields::Scheme;

/// How a yield with relative uncertainty r responds to its nuisance θ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Response {
    /// Log-normal, R = (1+r)^θ: CMS `combine`'s `lnN` with κ = 1+r.
    #[default]
    LogNormal,
    /// Gaussian, R = 1 + rθ, with R > 0 enforced (yields cannot turn negative).
    Gaussian,
}

/// Whether signal and background move together.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Correlation {
    /// One nuisance scales both (a single datacard row with a value in both columns).
    #[default]
    Correlated,
    /// An independent nuisance for the signal and for the background.
    Independent,
}

/// The nuisance model of the fit. `Default` (log-normal, correlated) reproduces the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NuisanceTreatment {
    /// Shape of the response.
    pub response: Response,
    /// Sharing between signal and background.
    pub correlation: Correlation,
}

/// The profiled likelihood at one κλ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    /// min_θ q(κλ, θ) = −2 ln L, normalised to the saturated model.
    pub q: f64,
    /// Best-fit signal nuisance θ_s (equal to θ_b when correlated).
    pub theta_signal: f64,
    /// Best-fit background nuisance θ_b.
    pub theta_background: f64,
}

/// A single-count likelihood for κλ.
#[derive(Debug, Clone, PartialEq)]
pub struct CountingLikelihood {
    signal: SignalModel,
    background: f64,
    observed: f64,
    rel_signal: f64,
    rel_background: f64,
    treatment: NuisanceTreatment,
}

impl CountingLikelihood {
    /// A likelihood for `observed` events given the signal model, the expected background and
    /// the relative uncertainties of `scheme`.
    pub fn new(
        signal: SignalModel,
        background: f64,
        observed: f64,
        scheme: &Scheme,
        treatment: NuisanceTreatment,
    ) -> Result<Self> {
        Ok(CountingLikelihood {
            signal,
            background: positive("background", background)?,
            observed: non_negative("observed events", observed)?,
            rel_signal: non_negative("relative signal uncertainty", scheme.signal)?,
            rel_background: non_negative("relative background uncertainty", scheme.background)?,
            treatment,
        })
    }

    /// The likelihood of the Asimov data set of the SM: n = s(κλ = 1) + b (the paper's choice).
    pub fn asimov_sm(
        signal: SignalModel,
        background: f64,
        scheme: &Scheme,
        treatment: NuisanceTreatment,
    ) -> Result<Self> {
        let observed = signal.yield_at(&Couplings::sm_with_kl(1.0)) + background;
        Self::new(signal, background, observed, scheme, treatment)
    }

    /// The observed (or Asimov) event count.
    pub fn observed(&self) -> f64 {
        self.observed
    }

    /// Profiles the nuisances at κλ = `kl` (other couplings at their SM values).
    pub fn profile(&self, kl: f64) -> Result<Profile> {
        let s = self.signal.yield_at(&Couplings::sm_with_kl(kl));
        if !(s.is_finite() && s >= 0.0) {
            return Err(StatsError::InvalidInput {
                name: "signal yield at this kappa_lambda",
                value: s,
                reason: "the parameterisation must give a finite, non-negative yield",
            });
        }
        let no_convergence = StatsError::NoConvergence { kl };
        let signal = Term::new(s, self.rel_signal, self.treatment.response);
        let background = Term::new(
            self.background,
            self.rel_background,
            self.treatment.response,
        );
        match self.treatment.correlation {
            Correlation::Correlated => {
                let ([t], q) = self
                    .minimise_over([1.0], [1.0], signal, background)
                    .ok_or(no_convergence)?;
                Ok(Profile {
                    q,
                    theta_signal: t,
                    theta_background: t,
                })
            }
            Correlation::Independent => {
                let ([ts, tb], q) = self
                    .minimise_over([1.0, 0.0], [0.0, 1.0], signal, background)
                    .ok_or(no_convergence)?;
                Ok(Profile {
                    q,
                    theta_signal: ts,
                    theta_background: tb,
                })
            }
        }
    }

    /// Minimises q over θ ∈ R^D where the signal nuisance is a_s·θ and the background one a_b·θ
    /// (D = 1 with a_s = a_b = [1]: correlated; D = 2 with unit vectors: independent).
    fn minimise_over<const D: usize>(
        &self,
        a_s: [f64; D],
        a_b: [f64; D],
        signal: Term,
        background: Term,
    ) -> Option<([f64; D], f64)> {
        let n = self.observed;
        let objective = |theta: &[f64; D]| {
            let dot = |a: &[f64; D]| a.iter().zip(theta).map(|(x, y)| x * y).sum::<f64>();
            let (rs, drs, d2rs) = signal.at(dot(&a_s))?;
            let (rb, drb, d2rb) = background.at(dot(&a_b))?;
            let mu = rs + rb;
            if !mu.is_finite() || mu <= 0.0 {
                return None;
            }
            let grad_mu: [f64; D] = std::array::from_fn(|i| drs * a_s[i] + drb * a_b[i]);
            // μ − n + n ln(n/μ) = n (d − ln(1+d)) with d = (μ − n)/n: no cancellation of
            // large terms when n is large, and never negative. It is μ at n = 0.
            let deviance = if n > 0.0 {
                let d = (mu - n) / n;
                n * (d - d.ln_1p()).max(0.0)
            } else {
                mu
            };
            let value = 2.0 * deviance + theta.iter().map(|t| t * t).sum::<f64>();
            let dq_dmu = 2.0 * (1.0 - n / mu);
            let d2q_dmu2 = 2.0 * n / (mu * mu);
            let grad = std::array::from_fn(|i| dq_dmu * grad_mu[i] + 2.0 * theta[i]);
            let hess = std::array::from_fn(|i| {
                std::array::from_fn(|j| {
                    let hess_mu = d2rs * a_s[i] * a_s[j] + d2rb * a_b[i] * a_b[j];
                    let unit = if i == j { 2.0 } else { 0.0 };
                    d2q_dmu2 * grad_mu[i] * grad_mu[j] + dq_dmu * hess_mu + unit
                })
            });
            Some((value, grad, hess))
        };
        minimise(objective, [0.0; D])
    }
}

/// One yield y with its response to a nuisance: y R(θ) and its first two derivatives.
#[derive(Debug, Clone, Copy)]
struct Term {
    nominal: f64,
    rel: f64,
    response: Response,
}

impl Term {
    fn new(nominal: f64, rel: f64, response: Response) -> Self {
        Term {
            nominal,
            rel,
            response,
        }
    }

    /// (y R, y R', y R'') at θ; `None` where a Gaussian response would make the yield ≤ 0.
    fn at(&self, theta: f64) -> Option<(f64, f64, f64)> {
        let y = self.nominal;
        match self.response {
            Response::LogNormal => {
                let ln_kappa = self.rel.ln_1p();
                let v = y * (ln_kappa * theta).exp();
                Some((v, v * ln_kappa, v * ln_kappa * ln_kappa))
            }
            Response::Gaussian => {
                let r = 1.0 + self.rel * theta;
                (r > 0.0).then_some((y * r, y * self.rel, 0.0))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::yields::YieldTable;

    fn setup(signal: f64, background: f64) -> (SignalModel, f64, Scheme) {
        let t = YieldTable::from_toml_str(crate::PAPER_YIELDS, "paper").unwrap();
        let model = SignalModel::from_table(&t).unwrap();
        let scheme = Scheme {
            name: "test".into(),
            signal,
            background,
        };
        (model, t.background, scheme)
    }

    #[test]
    fn stat_only_profile_is_the_poisson_deviance() {
        let (model, b, scheme) = setup(0.0, 0.0);
        let l =
            CountingLikelihood::asimov_sm(model, b, &scheme, NuisanceTreatment::default()).unwrap();
        let n = l.observed();
        assert!((n - (20.511 + 0.118 + 32.654)).abs() < 1e-9);
        assert!(l.profile(1.0).unwrap().q.abs() < 1e-12);
        let mu = model.yield_at(&Couplings::sm_with_kl(3.0)) + b;
        let want = 2.0 * (mu - n + n * (n / mu).ln());
        assert!((l.profile(3.0).unwrap().q - want).abs() < 1e-10);
    }

    #[test]
    fn nuisances_lower_q_and_pull_the_right_way() {
        for correlation in [Correlation::Correlated, Correlation::Independent] {
            for response in [Response::LogNormal, Response::Gaussian] {
                let (model, b, scheme) = setup(0.2, 0.1);
                let stat = Scheme {
                    signal: 0.0,
                    background: 0.0,
                    ..scheme.clone()
                };
                let treatment = NuisanceTreatment {
                    response,
                    correlation,
                };
                let l = CountingLikelihood::asimov_sm(model, b, &scheme, treatment).unwrap();
                let l0 = CountingLikelihood::asimov_sm(model, b, &stat, treatment).unwrap();
                // κλ = 3 predicts fewer events than the Asimov count: nuisances pull up.
                let p = l.profile(3.0).unwrap();
                assert!(p.q < l0.profile(3.0).unwrap().q);
                assert!(p.q > 0.0 && p.theta_signal > 0.0 && p.theta_background > 0.0);
                assert!(l.profile(1.0).unwrap().q.abs() < 1e-12);
            }
        }
    }

    #[test]
    fn correlated_log_normal_matches_a_brute_force_scan() {
        let (model, b, scheme) = setup(0.3, 0.2);
        let l =
            CountingLikelihood::asimov_sm(model, b, &scheme, NuisanceTreatment::default()).unwrap();
        let s = model.yield_at(&Couplings::sm_with_kl(-2.0));
        let n = l.observed();
        let q = |t: f64| {
            let mu = s * 1.3f64.powf(t) + b * 1.2f64.powf(t);
            2.0 * (mu - n + n * (n / mu).ln()) + t * t
        };
        let brute = (-4000..4000)
            .map(|i| q(i as f64 * 1e-3))
            .fold(f64::INFINITY, f64::min);
        let got = l.profile(-2.0).unwrap().q;
        assert!(
            got <= brute + 1e-12 && brute - got < 1e-5,
            "{got} vs {brute}"
        );
    }

    #[test]
    fn large_counts_converge() {
        let (model, _, scheme) = setup(0.3, 0.2);
        for response in [Response::LogNormal, Response::Gaussian] {
            for correlation in [Correlation::Correlated, Correlation::Independent] {
                let treatment = NuisanceTreatment {
                    response,
                    correlation,
                };
                let l = CountingLikelihood::new(model, 1e8, 1e8 + 20.0, &scheme, treatment);
                let p = l.unwrap().profile(15.0).unwrap();
                assert!(p.q.is_finite() && p.q >= 0.0, "{treatment:?}: {p:?}");
            }
        }
    }

    #[test]
    fn zero_observed_and_bad_inputs() {
        let (model, b, scheme) = setup(0.1, 0.1);
        let l =
            CountingLikelihood::new(model, b, 0.0, &scheme, NuisanceTreatment::default()).unwrap();
        assert!(l.profile(1.0).unwrap().q.is_finite());
        assert!(CountingLikelihood::new(model, b, -1.0, &scheme, Default::default()).is_err());
        assert!(CountingLikelihood::new(model, 0.0, 1.0, &scheme, Default::default()).is_err());
        let bad = Scheme {
            signal: f64::NAN,
            ..scheme
        };
        assert!(CountingLikelihood::new(model, b, 1.0, &bad, Default::default()).is_err());
    }
}
