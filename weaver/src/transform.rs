//! Standardisation and padding of one input variable, as weaver applies them.
//!
//! `clip((x − center) × scale, min, max)` when a center is given, the raw value otherwise;
//! then truncation to the group's length keeping the first particles (input order), and
//! padding: `constant` fills with `pad_value`, `wrap` repeats the event's own (transformed)
//! particles. (weaver-core's own `wrap` tiles the particles of the whole batch; repeating the
//! event's own keeps each event's input a function of that event only.)

/// How an event with fewer particles than the group's length is padded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PadMode {
    /// Fill with the variable's `pad_value`.
    Constant,
    /// Repeat the event's particles from the first one.
    Wrap,
}

/// One input variable and its transform.
#[derive(Debug, Clone, PartialEq)]
pub struct VarTransform {
    /// The variable (a new variable or an input column).
    pub name: String,
    /// Subtracted before scaling; `None`: the value is fed raw (no scale, no clip).
    pub center: Option<f64>,
    /// Multiplies the centred value.
    pub scale: f64,
    /// Lower clip of the standardised value.
    pub min: f64,
    /// Upper clip of the standardised value.
    pub max: f64,
    /// The value of constant padding.
    pub pad_value: f64,
}

impl VarTransform {
    /// A raw variable with weaver's defaults (scale 1, clip ±5, pad 0; unused without center).
    pub fn raw(name: &str) -> VarTransform {
        VarTransform {
            name: name.to_string(),
            center: None,
            scale: 1.0,
            min: -5.0,
            max: 5.0,
            pad_value: 0.0,
        }
    }

    /// The standardised value of `x`.
    pub fn apply(&self, x: f64) -> f64 {
        match self.center {
            Some(c) => ((x - c) * self.scale).clamp(self.min, self.max),
            None => x,
        }
    }

    /// Writes the `out.len()` model values of one event from its particle values `x`:
    /// transformed, truncated to `out.len()` in input order, padded by `mode`.
    pub fn fill(&self, x: &[f64], mode: PadMode, out: &mut [f32]) {
        let n = x.len().min(out.len());
        for (o, &v) in out.iter_mut().zip(&x[..n]) {
            *o = self.apply(v) as f32;
        }
        for k in n..out.len() {
            out[k] = match mode {
                PadMode::Wrap if n > 0 => out[k % n],
                _ => self.pad_value as f32,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(center: Option<f64>, scale: f64, min: f64, max: f64, pad: f64) -> VarTransform {
        VarTransform {
            name: "x".into(),
            center,
            scale,
            min,
            max,
            pad_value: pad,
        }
    }

    #[test]
    fn center_scale_and_clip() {
        let v = t(Some(1.7), 0.7, -5.0, 5.0, 0.0);
        assert!((v.apply(2.7) - 0.7).abs() < 1e-12);
        assert_eq!(v.apply(100.0), 5.0, "clipped at max");
        assert_eq!(
            v.apply(f64::NEG_INFINITY),
            -5.0,
            "log(0) is clipped, not NaN"
        );
        let unit = t(Some(0.0), 1.0, 0.0, 1.0, 0.0);
        assert_eq!(
            (unit.apply(-0.3), unit.apply(0.4), unit.apply(7.0)),
            (0.0, 0.4, 1.0)
        );
    }

    #[test]
    fn null_center_is_raw_without_clip() {
        let v = VarTransform::raw("x");
        assert_eq!(v.apply(123.0), 123.0);
        assert_eq!(v.apply(-9.5), -9.5);
    }

    #[test]
    fn wrap_repeats_the_events_own_particles_constant_fills() {
        let v = t(Some(1.0), 2.0, -5.0, 5.0, -1.0);
        let mut out = [0.0f32; 7];
        v.fill(&[1.0, 2.0, 3.0], PadMode::Wrap, &mut out);
        assert_eq!(out, [0.0, 2.0, 4.0, 0.0, 2.0, 4.0, 0.0]);
        v.fill(&[1.0, 2.0, 3.0], PadMode::Constant, &mut out);
        assert_eq!(
            out,
            [0.0, 2.0, 4.0, -1.0, -1.0, -1.0, -1.0],
            "pad_value is not transformed"
        );
        v.fill(&[], PadMode::Wrap, &mut out);
        assert_eq!(out, [-1.0; 7], "nothing to repeat: pad_value");
    }

    #[test]
    fn truncation_keeps_the_input_order() {
        let v = VarTransform::raw("x");
        let mut out = [0.0f32; 3];
        v.fill(&[5.0, 1.0, 9.0, 2.0, 7.0], PadMode::Wrap, &mut out);
        assert_eq!(out, [5.0, 1.0, 9.0], "the first particles, not the hardest");
    }
}
