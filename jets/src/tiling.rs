//! The (rapidity, φ) grid of the tiled N² strategy: tiles at least R wide, so that every
//! pair closer than R lies in the same or in adjacent tiles.

use std::f64::consts::TAU;

/// Rapidities beyond this go to the edge tiles (which extend to infinity), so that momenta
/// along the beam (rapidity ~1e5) do not make the grid huge.
const RAP_CAP: f64 = 10.0;

/// At most this many tiles per direction: wider tiles stay correct, and a tiny R must not
/// allocate millions of tiles.
const MAX_TILES_PER_AXIS: usize = 64;

/// A grid of n_rap × n_phi tiles; φ wraps around.
#[derive(Debug, Clone)]
pub(crate) struct Tiling {
    rap_min: f64,
    inv_rap_width: f64,
    n_rap: usize,
    n_phi: usize,
    inv_phi_width: f64,
}

impl Tiling {
    /// A grid for particles with rapidities in [rap_min, rap_max] and pair distance R.
    pub(crate) fn new(radius: f64, rap_min: f64, rap_max: f64) -> Self {
        let (lo, hi) = (
            rap_min.clamp(-RAP_CAP, RAP_CAP),
            rap_max.clamp(-RAP_CAP, RAP_CAP),
        );
        let span = (hi - lo).max(0.0);
        // floor() keeps each tile at least R wide; a single tile holds everything.
        let n_rap = ((span / radius).floor() as usize).clamp(1, MAX_TILES_PER_AXIS);
        // Two φ tiles would be each other's neighbour on both sides; use one instead.
        let n_phi = match (TAU / radius).floor() as usize {
            n if n >= 3 => n.min(MAX_TILES_PER_AXIS),
            _ => 1,
        };
        let width = if span > 0.0 { span / n_rap as f64 } else { 1.0 };
        Tiling {
            rap_min: lo,
            inv_rap_width: 1.0 / width,
            n_rap,
            n_phi,
            inv_phi_width: n_phi as f64 / TAU,
        }
    }

    /// The number of tiles.
    pub(crate) fn len(&self) -> usize {
        self.n_rap * self.n_phi
    }

    /// The tile of a point (φ in [0, 2π)).
    #[inline]
    pub(crate) fn tile(&self, rap: f64, phi: f64) -> usize {
        let ir = ((rap - self.rap_min) * self.inv_rap_width).floor();
        let ir = if ir <= 0.0 {
            0
        } else {
            (ir as usize).min(self.n_rap - 1)
        };
        let ip = ((phi * self.inv_phi_width) as usize).min(self.n_phi - 1);
        ir * self.n_phi + ip
    }

    /// A lower bound on the squared (rapidity, φ) distance from a point to any point of `tile`,
    /// shrunk by a margin far above rounding so that it never exceeds a computed distance.
    #[inline]
    pub(crate) fn min_distance2(&self, tile: usize, rap: f64, phi: f64) -> f64 {
        const MARGIN: f64 = 1e-9;
        let (ir, ip) = (tile / self.n_phi, tile % self.n_phi);
        let width = 1.0 / self.inv_rap_width;
        // The edge rows reach to infinite rapidity.
        let lo = if ir == 0 {
            f64::NEG_INFINITY
        } else {
            self.rap_min + ir as f64 * width
        };
        let hi = if ir + 1 == self.n_rap {
            f64::INFINITY
        } else {
            self.rap_min + (ir + 1) as f64 * width
        };
        let drap = (lo - rap).max(rap - hi).max(0.0);
        let dphi = if self.n_phi == 1 {
            0.0
        } else {
            let w = TAU / self.n_phi as f64;
            let (a, b) = (ip as f64 * w, (ip + 1) as f64 * w);
            if phi >= a && phi <= b {
                0.0
            } else {
                let wrap = |d: f64| {
                    let d = d.abs();
                    if d > std::f64::consts::PI { TAU - d } else { d }
                };
                wrap(phi - a).min(wrap(phi - b))
            }
        };
        let (drap, dphi) = ((drap - MARGIN).max(0.0), (dphi - MARGIN).max(0.0));
        drap * drap + dphi * dphi
    }

    /// The tile and its distinct neighbours (at most 9); returns how many were written.
    #[inline]
    pub(crate) fn neighbourhood(&self, tile: usize, out: &mut [usize; 9]) -> usize {
        let (ir, ip) = (tile / self.n_phi, tile % self.n_phi);
        let mut n = 0;
        let r_lo = ir.saturating_sub(1);
        let r_hi = (ir + 1).min(self.n_rap - 1);
        for r in r_lo..=r_hi {
            let row = r * self.n_phi;
            if self.n_phi == 1 {
                out[n] = row;
                n += 1;
            } else {
                let left = if ip == 0 { self.n_phi - 1 } else { ip - 1 };
                let right = if ip + 1 == self.n_phi { 0 } else { ip + 1 };
                out[n] = row + left;
                out[n + 1] = row + ip;
                out[n + 2] = row + right;
                n += 3;
            }
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_are_at_least_r_wide_and_wrap_in_phi() {
        let t = Tiling::new(0.4, -5.0, 5.0);
        assert_eq!(t.n_rap, 25);
        assert_eq!(t.n_phi, 15);
        let mut nb = [0; 9];
        // A tile at φ = 0 has the last φ column as a neighbour.
        let first = t.tile(0.0, 0.0);
        assert_eq!(t.neighbourhood(first, &mut nb), 9);
        assert!(nb[..9].contains(&(first + 14)));
        // An edge row in rapidity has six neighbours, and far-away rapidities clamp to it.
        assert_eq!(t.tile(-1e5, 0.1), t.tile(-5.0, 0.1));
        assert_eq!(t.neighbourhood(t.tile(-1e5, 0.1), &mut nb), 6);
        assert_eq!(t.tile(1e5, TAU - 1e-12), t.len() - 1);
    }

    #[test]
    fn distance_bounds_never_exceed_true_distances() {
        let t = Tiling::new(0.4, -4.0, 4.0);
        let mut nb = [0; 9];
        for k in 0..2000 {
            let (rap, phi) = (-5.0 + 0.005 * k as f64, (0.37 * k as f64) % TAU);
            let (rq, pq) = (
                rap + 0.3 * ((k % 7) as f64 - 3.0) / 3.0,
                (phi + 0.1 * (k % 5) as f64) % TAU,
            );
            let own = t.tile(rap, phi);
            let count = t.neighbourhood(own, &mut nb);
            let d = crate::pseudojet::rap_phi_distance2(rap, phi, rq, pq);
            let q_tile = t.tile(rq, pq);
            if nb[..count].contains(&q_tile) {
                assert!(t.min_distance2(q_tile, rap, phi) <= d, "k = {k}");
            }
            assert_eq!(t.min_distance2(own, rap, phi), 0.0);
        }
    }

    #[test]
    fn a_huge_radius_gives_one_tile() {
        let t = Tiling::new(1000.0, -3.0, 3.0);
        assert_eq!(t.len(), 1);
        let mut nb = [0; 9];
        assert_eq!(t.neighbourhood(0, &mut nb), 1);
    }
}
