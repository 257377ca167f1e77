//! The events of a selection as points on the mass plane with their weights, for the shape
//! fits of the uncertainty study (`hh4b stats uncertainty` with an `[ntuple]` section).

use crate::catalog::Catalog;
use crate::error::{Result, YieldsError};
use crate::working_point::downcast;
use datafusion::arrow::array::{Array, Float64Array};
use hh4b_stats::uncertainty::MassPoint;

/// (m1, m2, weight) of the `events` view's rows satisfying `condition` (SQL); `name` names the
/// selection in errors. A null mass or weight is an error naming its column and row.
pub fn mass_points(
    catalog: &Catalog,
    name: &str,
    condition: &str,
    m1: &str,
    m2: &str,
) -> Result<Vec<MassPoint>> {
    let sql = format!(
        "SELECT CAST({m1} AS DOUBLE) AS m1, CAST({m2} AS DOUBLE) AS m2, \
         CAST(weight AS DOUBLE) AS weight FROM events WHERE {condition}"
    );
    let result = catalog.sql(name, &sql)?;
    let mut points = Vec::with_capacity(result.num_rows());
    for batch in &result.batches {
        let column = |n: &str| -> Result<&Float64Array> {
            let array = batch
                .column_by_name(n)
                .ok_or_else(|| YieldsError::Result(format!("{name}: no column {n}")))?;
            downcast::<Float64Array>(array.as_ref(), n)
        };
        let (x, y, w) = (column("m1")?, column("m2")?, column("weight")?);
        for row in 0..batch.num_rows() {
            for (array, column) in [(x, m1), (y, m2), (w, "weight")] {
                if array.is_null(row) {
                    return Err(YieldsError::Result(format!(
                        "{name}: row {} has a null {column}",
                        points.len()
                    )));
                }
            }
            points.push(MassPoint {
                m1: x.value(row),
                m2: y.value(row),
                weight: w.value(row),
            });
        }
    }
    Ok(points)
}
