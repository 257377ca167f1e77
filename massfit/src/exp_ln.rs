//! `exp` and `ln` written in plain arithmetic and bit operations (fdlibm's algorithms), so a
//! loop of them vectorises, and they give the same bits on every CPU and every instruction set:
//! nothing here but IEEE additions, multiplications and divisions, which Rust never fuses.
//!
//! libm's `exp` and `log` are calls the compiler cannot vectorise, and they were half of the
//! mass fit's time. Both functions here are within one ulp of the exact result (fdlibm's
//! bound; `tests` checks them against the standard library's).

/// ln 2 split as fdlibm splits it: `LN2_HI` has its low 32 bits zero, so k · `LN2_HI` is exact
/// for every exponent k a double has.
const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
/// The rest of ln 2.
const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
/// 2⁵² + 2⁵¹: adding it rounds any |x| < 2⁵¹ to an integer held in the low mantissa bits.
const ROUNDING_SHIFT: f64 = 6_755_399_441_055_744.0;
/// 2⁵², whose mantissa bits are free to hold an integer < 2⁵².
const TWO_52: f64 = 4_503_599_627_370_496.0;
/// Above this e^x is infinite.
const EXP_OVERFLOW: f64 = 709.782_712_893_384;
/// Below this e^x is subnormal; `exp` returns 0 there (see its documentation).
const EXP_SUBNORMAL: f64 = -708.396_418_532_264_1;
const MANTISSA: u64 = 0x000f_ffff_ffff_ffff;
const EXPONENT_ONE: u64 = 0x3ff0_0000_0000_0000;
/// The mantissa bits of √2: a mantissa above it is halved, which puts m in [√2/2, √2).
const SQRT2_MANTISSA: u64 = 0x0006_a09e_667f_3bcd;

/// e^x to within one ulp, for x ≥ −708.39 (where e^x is a normal number); below that it
/// returns 0 (e^x < 2.3e−308 there: the fit's terms are sums of products of amplitudes
/// about 1e−3, so this changes no sum), above 709.78 infinity, and NaN for NaN.
#[inline(always)]
pub(crate) fn exp(x: f64) -> f64 {
    const P1: f64 = 1.666_666_666_666_660_190_37e-1;
    const P2: f64 = -2.777_777_777_701_559_338_42e-3;
    const P3: f64 = 6.613_756_321_437_934_361_17e-5;
    const P4: f64 = -1.653_390_220_546_525_153_90e-6;
    const P5: f64 = 4.138_136_797_057_238_460_39e-8;
    // x = k ln 2 + r with |r| ≤ ln 2 / 2; k is round(x / ln 2), read from the shifted bits.
    let shifted = x * std::f64::consts::LOG2_E + ROUNDING_SHIFT;
    let k = shifted - ROUNDING_SHIFT;
    let hi = x - k * LN2_HI;
    let lo = k * LN2_LO;
    let r = hi - lo;
    let t = r * r;
    let c = r - t * (P1 + t * (P2 + t * (P3 + t * (P4 + t * P5))));
    let e_r = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi);
    // 2^k from k's bits, for k in [−1022, 1024]: a positive k is applied as 2^(k−1) · 2, so
    // the biased exponent stays in [1, 2046].
    let positive = k > 0.0;
    let k_bits = shifted.to_bits().wrapping_sub(ROUNDING_SHIFT.to_bits());
    let k_bits = if positive {
        k_bits.wrapping_sub(1)
    } else {
        k_bits
    };
    let scale = f64::from_bits(k_bits.wrapping_add(1023) << 52);
    let value = e_r * scale * if positive { 2.0 } else { 1.0 };
    if x > EXP_OVERFLOW {
        f64::INFINITY
    } else if x < EXP_SUBNORMAL {
        0.0
    } else {
        value
    }
}

/// ln z to within one ulp for every z ≥ 0 (subnormals included): −∞ at 0, ∞ at ∞, NaN for
/// negative z and NaN.
#[inline(always)]
pub(crate) fn ln(z: f64) -> f64 {
    const LG1: f64 = 6.666_666_666_666_735_130e-1;
    const LG2: f64 = 3.999_999_999_940_941_908e-1;
    const LG3: f64 = 2.857_142_874_366_239_149e-1;
    const LG4: f64 = 2.222_219_843_214_978_396e-1;
    const LG5: f64 = 1.818_357_216_161_805_012e-1;
    const LG6: f64 = 1.531_383_769_920_937_332e-1;
    const LG7: f64 = 1.479_819_860_511_658_591e-1;
    // Subnormals are scaled into the normal range first (2⁵⁴ is exact).
    let subnormal = z < f64::MIN_POSITIVE;
    let normal = if subnormal {
        z * 18_014_398_509_481_984.0
    } else {
        z
    };
    let bits = normal.to_bits();
    // z = 2^e · m, m in [√2/2, √2); the exponent field is read as a float through 2⁵².
    let high_mantissa = (bits & MANTISSA) > SQRT2_MANTISSA;
    let m = f64::from_bits((bits & MANTISSA) | EXPONENT_ONE);
    let m = if high_mantissa { 0.5 * m } else { m };
    let field = f64::from_bits(TWO_52.to_bits() | (bits >> 52)) - TWO_52;
    let e =
        field - 1023.0 + if high_mantissa { 1.0 } else { 0.0 } - if subnormal { 54.0 } else { 0.0 };
    // ln m = ln(1 + f) = 2 atanh(s), s = f / (2 + f), with fdlibm's minimax polynomial.
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let s2 = s * s;
    let s4 = s2 * s2;
    let r = s4 * (LG2 + s4 * (LG4 + s4 * LG6)) + s2 * (LG1 + s4 * (LG3 + s4 * (LG5 + s4 * LG7)));
    let half_f2 = 0.5 * f * f;
    let value = e * LN2_HI - ((half_f2 - (s * (half_f2 + r) + e * LN2_LO)) - f);
    if z > 0.0 && z < f64::INFINITY {
        value
    } else if z == 0.0 {
        f64::NEG_INFINITY
    } else if z == f64::INFINITY {
        f64::INFINITY
    } else {
        f64::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in ulps between two finite doubles of the same sign.
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    /// Points spread over [lo, hi], with a fixed pseudo-random fill between the grid points.
    fn points(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        (0..n).map(move |k| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            let jitter = (state >> 11) as f64 / (1u64 << 53) as f64;
            lo + (hi - lo) * (k as f64 + jitter) / n as f64
        })
    }

    #[test]
    fn exp_is_within_one_ulp_of_the_standard_library() {
        // The fit's arguments are ≤ 0 (log-DCBs); the rest of the range for completeness.
        for x in points(-708.39, 709.78, 400_000).chain(points(-2.0, 2.0, 100_000)) {
            let (ours, std) = (exp(x), x.exp());
            assert!(ulps(ours, std) <= 1, "exp({x:e}) = {ours:e}, std {std:e}");
        }
        for x in [0.0, -0.0, 1e-300, -1e-300, 1.0, -1.0] {
            assert!(ulps(exp(x), x.exp()) <= 1, "exp({x:e})");
        }
        assert_eq!(exp(0.0), 1.0);
    }

    #[test]
    fn exp_at_the_edges() {
        assert_eq!(exp(710.0), f64::INFINITY);
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp(-709.0), 0.0);
        assert_eq!(exp(-1e6), 0.0);
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert!(exp(f64::NAN).is_nan());
        assert!(exp(EXP_SUBNORMAL + 1e-9) >= f64::MIN_POSITIVE);
    }

    #[test]
    fn ln_is_within_one_ulp_of_the_standard_library() {
        // The fit's arguments are z ≥ 1 (tails); every binade for completeness.
        let binades =
            (-1074..1024).flat_map(|e| points(1.0, 2.0, 64).map(move |m| m * 2f64.powi(e)));
        let wide = binades.filter(|z| *z > 0.0 && z.is_finite());
        for z in points(1.0, 1e4, 400_000)
            .chain(points(0.5, 2.0, 100_000))
            .chain(wide)
        {
            let (ours, std) = (ln(z), z.ln());
            assert!(ulps(ours, std) <= 1, "ln({z:e}) = {ours:e}, std {std:e}");
        }
        assert_eq!(ln(1.0), 0.0);
        assert_eq!(ln(f64::MIN_POSITIVE / 4.0), (f64::MIN_POSITIVE / 4.0).ln());
    }

    #[test]
    fn ln_at_the_edges() {
        assert_eq!(ln(0.0), f64::NEG_INFINITY);
        assert_eq!(ln(f64::INFINITY), f64::INFINITY);
        assert!(ln(-1.0).is_nan());
        assert!(ln(f64::NAN).is_nan());
        assert!(ln(f64::NEG_INFINITY).is_nan());
        assert_eq!(ln(f64::MAX), f64::MAX.ln());
    }
}
