//! `NtupleJets`: jets an ntuple already holds (`jet_pt`, ..., `jet_sophonAK4_probB`, as the
//! paper's ntupler writes them) exposed as the products of a clustering producer, so that
//! trigger and b-tag configs run on them without re-clustering or re-tagging.
//!
//! Products (the contract of [`super::products`], one entry per jet, by decreasing pT):
//! `px, py, pz` (computed from pT, η, φ), `energy, pt, eta, phi, mass` (read), and each
//! product of `products` that is configured: `n_constituents`, `hadron_flavour` (List<Int32>),
//! `prob_b`, `prob_c`, `prob_l` (the SophonAK4 scores, as the `SophonAK4` producer names
//! them), `sd_mass`, `trimmed_mass` (List<Float32>). An ntuple does not say which particles a
//! jet holds, so there is no `constituents` product and `SophonAK4` cannot run on these jets,
//! unless `constituents` names a column that does (DelphesSource's `jet_candidates`: per jet,
//! its particles' indices): then `n_constituents` and `constituents` come from it.

use hh4b_framework::arrow::array::ArrayRef;
use hh4b_framework::arrow::datatypes::{ArrowPrimitiveType, DataType, Float32Type, Int32Type};
use hh4b_framework::error::did_you_mean;
use hh4b_framework::{
    BuildContext, ColumnSpec, Configurable, EventBatch, Jagged, JaggedBuilder, ModuleError,
    Producer, ProductSpec, list_of,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The kinematic columns read, after the prefix, in product order.
const READ: [&str; 5] = ["energy", "pt", "eta", "phi", "mass"];

/// The products that `products` may map to columns, and whether they are integers.
const EXTRAS: [(&str, bool); 7] = [
    ("n_constituents", true),
    ("hadron_flavour", true),
    ("prob_b", false),
    ("prob_c", false),
    ("prob_l", false),
    ("sd_mass", false),
    ("trimmed_mass", false),
];

fn default_prefix() -> String {
    "jet_".into()
}

/// The paper's AK4 jet branches (MODELS.md).
fn default_products() -> BTreeMap<String, String> {
    [
        ("n_constituents", "jet_nparticles"),
        ("hadron_flavour", "jet_hadronFlavor"),
        ("prob_b", "jet_sophonAK4_probB"),
        ("prob_c", "jet_sophonAK4_probC"),
        ("prob_l", "jet_sophonAK4_probL"),
    ]
    .into_iter()
    .map(|(p, c)| (p.to_string(), c.to_string()))
    .collect()
}

/// Parameters of [`NtupleJets`]. The defaults read the paper's AK4 jets; for its AK8 jets:
/// `prefix = "fj_"`, `products = { sd_mass = "fj_sdmass", trimmed_mass = "fj_trmass" }`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NtupleJetsParams {
    /// Prefix of the kinematic columns (List<Float32>): PREFIX{pt,eta,phi,energy,mass}.
    #[serde(default = "default_prefix")]
    pub prefix: String,
    /// Further products, each read from a column: n_constituents and hadron_flavour
    /// (List<Int32>; a float column of whole numbers, as the ntupler writes jet_nparticles,
    /// is taken too), prob_b, prob_c, prob_l, sd_mass, trimmed_mass (List<Float32>).
    /// Default: the paper's AK4 branches (jet_nparticles, jet_hadronFlavor, jet_sophonAK4_probB/C/L).
    #[serde(default = "default_products")]
    pub products: BTreeMap<String, String>,
    /// A List<List<Int32>> column holding, per jet, the indices of its particles in the
    /// event's particle columns (DelphesSource's `jet_candidates`, `fj_candidates`): the
    /// jets' `n_constituents` and `constituents` products, so that `SophonAK4` can tag them.
    #[serde(default)]
    pub constituents: Option<String>,
}

/// Exposes an ntuple's jets as the products of a clustering producer.
#[derive(Debug)]
pub struct NtupleJets {
    /// The columns of `READ`.
    kinematics: [String; 5],
    /// Configured extras, in `EXTRAS` order: (product, column, integer).
    extras: Vec<(&'static str, String, bool)>,
    /// The column of the jets' particle indices, if any.
    constituents: Option<String>,
}

impl Configurable for NtupleJets {
    const TYPE: &'static str = "NtupleJets";
    const SUMMARY: &'static str = "Jets stored in the input (jet_pt, ..., jet_sophonAK4_probB) as the products of a jet producer";
    type Params = NtupleJetsParams;

    fn build(p: NtupleJetsParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        for name in p.products.keys() {
            if !EXTRAS.iter().any(|(e, _)| e == name) {
                return Err(ModuleError::config(format!(
                    "products: unknown product '{name}'{} (products: {})",
                    did_you_mean(name, EXTRAS.iter().map(|(e, _)| *e)),
                    EXTRAS.map(|(e, _)| e).join(", ")
                )));
            }
        }
        if let (Some(list), Some(count)) = (&p.constituents, p.products.get("n_constituents")) {
            return Err(ModuleError::config(format!(
                "products.n_constituents ('{count}') and constituents ('{list}') both give the \
                 jets' constituent counts: drop one (`products = {{}}` leaves none)"
            )));
        }
        let extras = EXTRAS
            .iter()
            .filter_map(|&(name, int)| p.products.get(name).map(|c| (name, c.clone(), int)))
            .collect();
        Ok(NtupleJets {
            kinematics: READ.map(|c| format!("{}{c}", p.prefix)),
            extras,
            constituents: p.constituents,
        })
    }
}

/// The jet order of each event: by decreasing pT, ties in the ntuple's order.
fn pt_order(pt: &Jagged<'_, f32>, name: &str, rows: usize) -> Result<Vec<Vec<usize>>, ModuleError> {
    (0..rows)
        .map(|row| {
            let pt = pt.event(row);
            if pt.iter().any(|v| v.is_nan()) {
                return Err(ModuleError::event(row, format!("'{name}' has a NaN")));
            }
            let mut order: Vec<usize> = (0..pt.len()).collect();
            order.sort_by(|&a, &b| pt[b].total_cmp(&pt[a]));
            Ok(order)
        })
        .collect()
}

/// Column `name` in the jet order, after checking it has one entry per jet.
fn reordered<P: ArrowPrimitiveType>(
    events: &EventBatch,
    name: &str,
    order: &[Vec<usize>],
) -> Result<ArrayRef, ModuleError> {
    in_jet_order::<P>(events.jagged::<P>(name)?, name, order)
}

/// An integer column in the jet order. The paper's ntupler stores `jet_nparticles` as floats
/// (shared/reference/NTUPLER.md §5): those are taken when every value is a whole number.
fn reordered_int(
    events: &EventBatch,
    name: &str,
    order: &[Vec<usize>],
) -> Result<ArrayRef, ModuleError> {
    if events.jagged::<Int32Type>(name).is_ok() {
        return reordered::<Int32Type>(events, name, order);
    }
    let floats = events.jagged::<Float32Type>(name)?;
    let mut ints = JaggedBuilder::<Int32Type>::default();
    for row in 0..floats.len() {
        for &v in floats.event(row) {
            if v.fract() != 0.0 || !(v.abs() < 2.0e9) {
                return Err(ModuleError::event(
                    row,
                    format!("'{name}' holds {v}, not a whole number of this integer product"),
                ));
            }
            ints.push(v as i32);
        }
        ints.end_event();
    }
    let ints = ints.finish();
    in_jet_order::<Int32Type>(Jagged::new::<Int32Type>(name, ints.as_ref())?, name, order)
}

fn in_jet_order<P: ArrowPrimitiveType>(
    column: Jagged<'_, P::Native>,
    name: &str,
    order: &[Vec<usize>],
) -> Result<ArrayRef, ModuleError> {
    let mut out = JaggedBuilder::<P>::default();
    for (row, jets) in order.iter().enumerate() {
        let values = column.event(row);
        if values.len() != jets.len() {
            return Err(ModuleError::event(
                row,
                format!(
                    "'{name}' has {} entries for {} jets",
                    values.len(),
                    jets.len()
                ),
            ));
        }
        jets.iter().for_each(|&j| out.push(values[j]));
        out.end_event();
    }
    Ok(out.finish())
}

impl Producer for NtupleJets {
    fn consumes(&self) -> Vec<ColumnSpec> {
        let mut out: Vec<ColumnSpec> = self
            .kinematics
            .iter()
            .map(|c| ColumnSpec::exact(c, list_of(DataType::Float32)))
            .collect();
        out.extend(self.extras.iter().map(|(_, column, int)| match int {
            true => ColumnSpec::numeric_list(column),
            false => ColumnSpec::exact(column, list_of(DataType::Float32)),
        }));
        out.extend(
            self.constituents
                .iter()
                .map(|c| ColumnSpec::exact(c, list_of(list_of(DataType::Int32)))),
        );
        out
    }

    fn produces(&self) -> Vec<ProductSpec> {
        let f32_list = list_of(DataType::Float32);
        let mut out: Vec<ProductSpec> = ["px", "py", "pz"]
            .into_iter()
            .chain(READ)
            .map(|n| ProductSpec::new(n, f32_list.clone()))
            .collect();
        out.extend(self.extras.iter().map(|(name, _, int)| {
            let item = if *int {
                DataType::Int32
            } else {
                DataType::Float32
            };
            ProductSpec::new(*name, list_of(item))
        }));
        if self.constituents.is_some() {
            let i32_list = list_of(DataType::Int32);
            out.push(ProductSpec::new("n_constituents", i32_list.clone()));
            out.push(ProductSpec::new("constituents", i32_list));
        }
        out
    }

    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError> {
        let [energy, pt, eta, phi, mass] = &self.kinematics;
        let order = pt_order(&events.jagged::<Float32Type>(pt)?, pt, events.num_rows())?;
        let read = |name: &str| reordered::<Float32Type>(events, name, &order);
        let (e_col, pt_col, eta_col, phi_col) = (read(energy)?, read(pt)?, read(eta)?, read(phi)?);
        let (pts, etas, phis) = (
            Jagged::new::<Float32Type>(pt, pt_col.as_ref())?,
            Jagged::new::<Float32Type>(eta, eta_col.as_ref())?,
            Jagged::new::<Float32Type>(phi, phi_col.as_ref())?,
        );
        let component = |f: fn(f64, f64, f64) -> f64| {
            let mut b = JaggedBuilder::<Float32Type>::default();
            for row in 0..events.num_rows() {
                let jets = pts
                    .event(row)
                    .iter()
                    .zip(etas.event(row))
                    .zip(phis.event(row));
                jets.for_each(|((&p, &e), &phi)| {
                    b.push(f(f64::from(p), f64::from(e), f64::from(phi)) as f32)
                });
                b.end_event();
            }
            b.finish()
        };
        let mut out = vec![
            component(|pt, _, phi| pt * phi.cos()),
            component(|pt, _, phi| pt * phi.sin()),
            component(|pt, eta, _| pt * eta.sinh()),
            e_col,
            pt_col,
            eta_col,
            phi_col,
            read(mass)?,
        ];
        for (_, column, int) in &self.extras {
            out.push(match int {
                true => reordered_int(events, column, &order)?,
                false => read(column)?,
            });
        }
        if let Some(column) = &self.constituents {
            out.extend(constituents_in_jet_order(events, column, &order)?);
        }
        Ok(out)
    }
}

/// The `n_constituents` and `constituents` products from a column of each jet's particle
/// indices, in the jet order; an index outside the event's particles is left to the reader of
/// the particles (`SophonAK4` checks each against them).
fn constituents_in_jet_order(
    events: &EventBatch,
    name: &str,
    order: &[Vec<usize>],
) -> Result<[ArrayRef; 2], ModuleError> {
    let per_jet = events.nested::<Int32Type>(name)?;
    let (mut counts, mut indices) = (
        JaggedBuilder::<Int32Type>::default(),
        JaggedBuilder::<Int32Type>::default(),
    );
    for (row, jets) in order.iter().enumerate() {
        let lists: Vec<&[i32]> = per_jet.objects(row).collect();
        if lists.len() != jets.len() {
            return Err(ModuleError::event(
                row,
                format!("'{name}' has {} lists for {} jets", lists.len(), jets.len()),
            ));
        }
        for &j in jets {
            counts.push(lists[j].len() as i32);
            lists[j].iter().for_each(|&k| indices.push(k));
        }
        counts.end_event();
        indices.end_event();
    }
    Ok([counts.finish(), indices.finish()])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::RootSource;
    use crate::io::root_source::tests::{drain, fixture};
    use crate::trigger::{BTagCount, FourJet};
    use hh4b_framework::harness::{BatchBuilder, configure, filter, produce, refused};

    fn jets(pt: &[f32], extra: &[f32]) -> EventBatch {
        let n = pt.len();
        BatchBuilder::new(1)
            .list_f32("j_pt", &[pt])
            .list_f32("j_eta", &[&vec![0.5; n]])
            .list_f32("j_phi", &[&(0..n).map(|i| i as f32).collect::<Vec<_>>()])
            .list_f32("j_energy", &[&vec![300.0; n]])
            .list_f32("j_mass", &[&vec![10.0; n]])
            .list_f32("j_b", &[extra])
            .build()
    }

    fn module() -> NtupleJets {
        configure("prefix = 'j_'\nproducts = { prob_b = 'j_b' }").unwrap()
    }

    #[test]
    fn constituent_lists_follow_their_jets_into_pt_order() {
        let m: NtupleJets =
            configure("prefix = 'j_'\nproducts = {}\nconstituents = 'j_parts'").unwrap();
        let mut lists = hh4b_framework::NestedBuilder::<Int32Type>::default();
        lists.push_object([4, 0]);
        lists.push_object([1, 2, 3]);
        lists.end_event();
        let mut batch = jets(&[50.0, 100.0], &[0.0, 0.0]);
        batch.insert("j_parts", lists.finish()).unwrap();
        let out = produce(&m, "ak4", &batch).unwrap();
        let n = out.jagged::<Int32Type>("ak4.n_constituents").unwrap();
        let c = out.jagged::<Int32Type>("ak4.constituents").unwrap();
        assert_eq!(
            (n.event(0), c.event(0)),
            (&[3, 2][..], &[1, 2, 3, 4, 0][..])
        );
        // One list short of the jets is an error naming the column.
        let mut short = hh4b_framework::NestedBuilder::<Int32Type>::default();
        short.push_object([0]);
        short.end_event();
        let mut batch = jets(&[50.0, 100.0], &[0.0, 0.0]);
        batch.insert("j_parts", short.finish()).unwrap();
        let e = produce(&m, "ak4", &batch).unwrap_err().to_string();
        assert!(e.contains("'j_parts' has 1 lists for 2 jets"), "{e}");
        // Two sources of the counts are refused.
        let e = refused::<NtupleJets>("constituents = 'j_parts'");
        assert!(
            e[0].contains("products.n_constituents ('jet_nparticles') and constituents"),
            "{e:?}"
        );
    }

    #[test]
    fn a_float_count_of_whole_numbers_is_taken_and_a_fraction_refused() {
        let m: NtupleJets =
            configure("prefix = 'j_'\nproducts = { n_constituents = 'j_b' }").unwrap();
        let out = produce(&m, "ak4", &jets(&[50.0, 100.0], &[12.0, 30.0])).unwrap();
        let n = out.jagged::<Int32Type>("ak4.n_constituents").unwrap();
        assert_eq!(
            n.event(0),
            [30, 12],
            "as the ntupler's vector<float>, in pT order"
        );
        let e = produce(&m, "ak4", &jets(&[50.0, 100.0], &[12.5, 30.0]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("'j_b' holds 12.5, not a whole number"), "{e}");
    }

    #[test]
    fn jets_come_out_by_decreasing_pt_with_their_scores() {
        let out = produce(
            &module(),
            "ak4",
            &jets(&[50.0, 100.0, 50.0], &[0.1, 0.2, 0.3]),
        )
        .unwrap();
        let col = |name: &str| out.jagged::<Float32Type>(name).unwrap().event(0).to_vec();
        assert_eq!(col("ak4.pt"), [100.0, 50.0, 50.0]);
        assert_eq!(
            col("ak4.prob_b"),
            [0.2, 0.1, 0.3],
            "ties keep the ntuple's order"
        );
        assert_eq!(col("ak4.phi"), [1.0, 0.0, 2.0]);
        let px = col("ak4.px");
        assert!((px[0] - 100.0 * 1f32.cos()).abs() < 1e-4 && (px[1] - 50.0).abs() < 1e-4);
        assert!((col("ak4.pz")[0] - 100.0 * 0.5f32.sinh()).abs() < 1e-4);
    }

    #[test]
    fn misaligned_columns_and_unknown_products_are_errors() {
        let e = produce(&module(), "ak4", &jets(&[50.0, 100.0], &[0.1])).unwrap_err();
        assert!(
            e.to_string().contains("'j_b' has 1 entries for 2 jets"),
            "{e}"
        );
        let e = configure::<NtupleJets>("products = { prob_bb = 'x' }").unwrap_err();
        assert!(
            e[0].contains("unknown product 'prob_bb' (did you mean 'prob_b'?)"),
            "{e:?}"
        );
    }

    /// The paper's trigger configs on the ntuple's jets reproduce the ntupler's own flags.
    #[test]
    fn triggers_on_ntuple_jets_give_the_ntuplers_flags() {
        let mut source: RootSource =
            configure(&format!("files = ['{}']", fixture("ntuple_uproot.root"))).unwrap();
        let events = hh4b_framework::EventBatch::from_record_batch(&drain(&mut source, 1000));
        let mut all = events.clone();
        let products = produce(&configure::<NtupleJets>("").unwrap(), "ak4", &events).unwrap();
        for name in products.column_names() {
            all.insert(name, products.column(name).unwrap().clone())
                .unwrap();
        }
        let four_jet: FourJet = configure("jets = 'ak4'").unwrap();
        let btag = |k: usize, wp: f64| -> BTagCount {
            configure(&format!(
                "jets = 'ak4'\nscore = 'ak4.prob_b'\nmin_count = {k}\nscore_min = {wp}"
            ))
            .unwrap()
        };
        let four_j = filter(&four_jet, &all).unwrap();
        let three_b = filter(&btag(3, 0.0243), &all).unwrap();
        let two_b = filter(&btag(2, 0.643), &all).unwrap();
        let flag = |name: &str| -> Vec<bool> {
            all.boolean(name)
                .unwrap()
                .iter()
                .map(|v| v == Some(true))
                .collect()
        };
        assert!(flag("pass_selection").iter().filter(|&&p| p).count() > 10);
        assert_eq!(four_j, flag("pass_selection"));
        let and =
            |a: &[bool]| -> Vec<bool> { a.iter().zip(&four_j).map(|(x, y)| *x && *y).collect() };
        assert_eq!(and(&three_b), flag("pass_4j3b_selection"));
        assert_eq!(and(&two_b), flag("pass_4j2b_selection"));
    }
}
