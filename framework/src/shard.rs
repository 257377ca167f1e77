//! Shards: the I-th of N disjoint parts of a job's events (`hh4b run --shard I/N`).
//!
//! A source that can be split says what parts its events fall into ([`Source::parts`]: files,
//! row groups, blocks of toy events); shard I of N takes a contiguous run of whole parts,
//! cut where the running count of events crosses (I-1)/N and I/N of the total. So the N
//! shards hold exactly the events of the unsharded job, in the same batches, and what they
//! accumulate merges into what the unsharded job accumulates ([`crate::executor::merge`]).
//!
//! [`Source::parts`]: crate::module::Source::parts

use std::fmt;
use std::ops::Range;
use std::str::FromStr;

/// Shard `index` (1-based) of `count`, written `I/N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(into = "String", try_from = "String")]
pub struct Shard {
    /// Which shard, 1 ..= count.
    pub index: usize,
    /// How many shards the job is split into.
    pub count: usize,
}

impl Shard {
    /// Shard `index` of `count`, checked.
    pub fn new(index: usize, count: usize) -> Result<Shard, String> {
        if count == 0 || index == 0 || index > count {
            return Err(format!(
                "shard {index}/{count}: I/N needs 1 <= I <= N (e.g. 1/4 .. 4/4)"
            ));
        }
        Ok(Shard { index, count })
    }

    /// The parts of a source whose parts hold `events` that this shard reads: cut at the
    /// part boundary where the running total first reaches (I-1)/N and I/N of all events.
    pub fn parts(&self, events: &[u64]) -> Range<usize> {
        let total: u128 = events.iter().map(|&e| e as u128).sum();
        // The first part whose start is at or after `k/N` of the events.
        let cut = |k: usize| -> usize {
            let target = total * k as u128;
            let mut start: u128 = 0;
            for (i, &e) in events.iter().enumerate() {
                if start * self.count as u128 >= target {
                    return i;
                }
                start += e as u128;
            }
            events.len()
        };
        let end = if self.index == self.count {
            events.len()
        } else {
            cut(self.index)
        };
        cut(self.index - 1).min(end)..end
    }

    /// The name of its output directory inside the job's (`shard-2-of-4`).
    pub fn dir_name(&self) -> String {
        format!("shard-{}-of-{}", self.index, self.count)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl From<Shard> for String {
    fn from(s: Shard) -> String {
        s.to_string()
    }
}

impl TryFrom<String> for Shard {
    type Error = String;

    fn try_from(s: String) -> Result<Shard, String> {
        s.parse()
    }
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Shard, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("shard '{s}': write it I/N, e.g. 2/4"))?;
        let parse = |v: &str| {
            v.trim()
                .parse::<usize>()
                .map_err(|_| format!("shard '{s}': I and N must be whole numbers"))
        };
        Shard::new(parse(i)?, parse(n)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn split(events: &[u64], n: usize) -> Vec<Range<usize>> {
        (1..=n)
            .map(|i| Shard::new(i, n).unwrap().parts(events))
            .collect()
    }

    #[test]
    fn shards_are_disjoint_contiguous_and_cover_every_part() {
        for events in [
            vec![10u64; 7],
            vec![1, 100, 1, 1, 50, 3],
            vec![0, 0, 5],
            vec![4],
            vec![],
        ] {
            for n in 1..=6 {
                let ranges = split(&events, n);
                assert_eq!(ranges[0].start, 0);
                assert_eq!(ranges[n - 1].end, events.len());
                for w in ranges.windows(2) {
                    assert_eq!(w[0].end, w[1].start, "{events:?} in {n}");
                }
            }
        }
    }

    #[test]
    fn equal_parts_are_shared_out_evenly() {
        assert_eq!(split(&[10; 8], 4), vec![0..2, 2..4, 4..6, 6..8]);
        assert_eq!(split(&[10; 3], 2), vec![0..2, 2..3]);
    }

    #[test]
    fn i_of_n_is_read_and_checked() {
        assert_eq!("2/4".parse::<Shard>(), Ok(Shard { index: 2, count: 4 }));
        assert_eq!(Shard::new(3, 4).unwrap().to_string(), "3/4");
        assert_eq!(Shard::new(3, 4).unwrap().dir_name(), "shard-3-of-4");
        for bad in ["0/4", "5/4", "1/0", "x/2", "3"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}
