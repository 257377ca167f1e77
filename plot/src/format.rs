//! Tick labels that stay short whatever the scale (probabilities of 1e-4, yields of 1e6).

/// A number in at most about six characters: plain for 0.01 ≤ |v| < 10⁴, else scientific.
pub fn tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-2..1e4).contains(&a) {
        format!("{v:.1e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else {
        // Three significant digits, trailing zeros trimmed.
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_at_every_scale() {
        assert_eq!(tick(0.0), "0");
        assert_eq!(tick(0.0125), "0.0125");
        assert_eq!(tick(2.5), "2.5");
        assert_eq!(tick(40.0), "40");
        assert_eq!(tick(1250.0), "1250");
        assert_eq!(tick(2.0e-4), "2.0e-4");
        assert_eq!(tick(3.0e6), "3.0e6");
    }
}
