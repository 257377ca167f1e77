//! A generator-level filter on an event's partons, before fragmentation: what real analyses
//! apply to their multijet samples to populate the corner a trigger keeps (the paper's
//! S-appendix "Physics samples and trigger selections": four generator-level jets above
//! (70, 50, 35, 35) GeV and an HT above 240 GeV). It needs the hard process alone, a few per
//! cent of a full event, so the events it rejects cost almost nothing.

use crate::Generator;

/// Thresholds on the partons the filter counts: those with pT above `PARTON_HT_PT_MIN` and
/// |eta| below `PARTON_HT_ABS_ETA_MAX` (hard process, extra radiation and gluon splittings).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PartonFilter {
    /// Least scalar pT sum of the counted partons (GeV).
    pub min_ht: Option<f64>,
    /// Least pT of the leading, second, ... counted parton (GeV); an event with fewer counted
    /// partons than thresholds fails.
    pub min_leading_pt: Vec<f64>,
}

impl PartonFilter {
    /// Whether it keeps every event.
    pub fn keeps_all(&self) -> bool {
        self.min_ht.is_none() && self.min_leading_pt.is_empty()
    }

    /// Whether event `number` of `generator` passes.
    pub fn accepts(&self, generator: &Generator, number: u64) -> bool {
        let pts = generator.parton_pts(number);
        let ht_passes = self.min_ht.is_none_or(|min| pts.iter().sum::<f64>() >= min);
        ht_passes
            && pts.len() >= self.min_leading_pt.len()
            && pts
                .iter()
                .zip(&self.min_leading_pt)
                .all(|(pt, min)| pt >= min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Process;

    #[test]
    fn each_threshold_keeps_what_the_counted_partons_say() {
        let generator = Generator::new(Process::Qcd, 5);
        let filter = PartonFilter {
            min_ht: Some(250.0),
            min_leading_pt: vec![100.0, 60.0, 30.0],
        };
        let (mut kept, mut third_decides) = (0, 0);
        for number in 0..4000 {
            let pts = generator.parton_pts(number);
            assert!(pts.windows(2).all(|w| w[0] >= w[1]), "{pts:?}");
            let ht = pts.iter().sum::<f64>() >= 250.0;
            let leading = pts.len() >= 3 && pts[0] >= 100.0 && pts[1] >= 60.0 && pts[2] >= 30.0;
            assert_eq!(
                filter.accepts(&generator, number),
                ht && leading,
                "event {number}"
            );
            kept += usize::from(ht && leading);
            third_decides +=
                usize::from(ht && pts.len() >= 2 && pts[0] >= 100.0 && pts[1] >= 60.0 && !leading);
        }
        // Both outcomes occur, and the third threshold alone rejects some events.
        assert!(
            kept > 100 && kept < 3900 && third_decides > 10,
            "{kept} {third_decides}"
        );
    }

    #[test]
    fn an_empty_filter_keeps_every_event() {
        let generator = Generator::new(Process::Qcd, 5);
        let filter = PartonFilter::default();
        assert!(filter.keeps_all());
        assert!((0..200).all(|n| filter.accepts(&generator, n)));
    }
}
