//! The analysis's scalar SQL functions, registered on every session:
//!
//! | function | value |
//! |---|---|
//! | `in_circle(m1, m2, cx, cy, r)` | (m1−cx)² + (m2−cy)² < r² |
//! | `in_ellipse(m1, m2, cx, cy, a, b)` | (u/a)² + (v/b)² < 1, u along the diagonal m1 = m2, v across it |
//! | `asimov_z(s, b, rel_unc_b)` | Z_A with σ_b = rel_unc_b · b (null where undefined) |
//! | `d_hh(m1, m2, alpha)` | \|m1 − α·m2\| / √(1 + α²), the resolved pairing distance |
//!
//! Arguments are coerced to Float64; a null argument gives a null result. The windows are open
//! (a point on the boundary is outside), as the paper writes them with `<`.

use datafusion::arrow::array::{Array, ArrayRef, BooleanArray, Float64Array};
use datafusion::arrow::compute::cast;
use datafusion::arrow::datatypes::DataType;
use datafusion::common::{DataFusionError, Result};
use datafusion::logical_expr::{ColumnarValue, ScalarUDF, Volatility, create_udf};
use datafusion::prelude::SessionContext;
use std::sync::Arc;

/// Registers `in_circle`, `in_ellipse`, `asimov_z` and `d_hh` on `ctx`.
pub fn register(ctx: &SessionContext) {
    for udf in [
        float_udf("in_circle", 5, DataType::Boolean, |a| {
            bool_array(a, |v| {
                let (du, dv) = (v[0] - v[2], v[1] - v[3]);
                du * du + dv * dv < v[4] * v[4]
            })
        }),
        float_udf("in_ellipse", 6, DataType::Boolean, |a| {
            bool_array(a, |v| {
                let (dx, dy) = (v[0] - v[2], v[1] - v[3]);
                let along = (dx + dy) / std::f64::consts::SQRT_2;
                let across = (dx - dy) / std::f64::consts::SQRT_2;
                (along / v[4]).powi(2) + (across / v[5]).powi(2) < 1.0
            })
        }),
        float_udf("asimov_z", 3, DataType::Float64, |a| {
            float_array(a, |v| {
                hh4b_stats::asimov_significance_rel(v[0], v[1], v[2])
                    .ok()
                    .filter(|z| z.is_finite())
            })
        }),
        float_udf("d_hh", 3, DataType::Float64, |a| {
            float_array(a, |v| {
                Some((v[0] - v[2] * v[1]).abs() / (1.0 + v[2] * v[2]).sqrt())
            })
        }),
    ] {
        ctx.register_udf(udf);
    }
}

/// A UDF of `arity` Float64 arguments computed row by row by `body` over Float64 arrays.
fn float_udf(
    name: &'static str,
    arity: usize,
    returns: DataType,
    body: fn(&[&Float64Array]) -> ArrayRef,
) -> ScalarUDF {
    create_udf(
        name,
        vec![DataType::Float64; arity],
        returns,
        Volatility::Immutable,
        Arc::new(move |args: &[ColumnarValue]| {
            let arrays = ColumnarValue::values_to_arrays(args)?;
            let floats = arrays
                .iter()
                .map(|a| cast(a, &DataType::Float64).map_err(DataFusionError::from))
                .collect::<Result<Vec<_>>>()?;
            let typed: Vec<&Float64Array> = floats
                .iter()
                .map(|a| {
                    a.as_any().downcast_ref::<Float64Array>().ok_or_else(|| {
                        DataFusionError::Internal(format!("{name}: argument is not Float64"))
                    })
                })
                .collect::<Result<_>>()?;
            Ok(ColumnarValue::Array(body(&typed)))
        }),
    )
}

/// The row's argument values, or `None` if any is null.
fn row(args: &[&Float64Array], i: usize) -> Option<Vec<f64>> {
    args.iter()
        .map(|a| a.is_valid(i).then(|| a.value(i)))
        .collect()
}

fn rows(args: &[&Float64Array]) -> usize {
    args.first().map_or(0, |a| a.len())
}

fn bool_array(args: &[&Float64Array], f: impl Fn(&[f64]) -> bool) -> ArrayRef {
    let values: BooleanArray = (0..rows(args))
        .map(|i| row(args, i).map(|v| f(&v)))
        .collect();
    Arc::new(values)
}

fn float_array(args: &[&Float64Array], f: impl Fn(&[f64]) -> Option<f64>) -> ArrayRef {
    let values: Float64Array = (0..rows(args))
        .map(|i| row(args, i).and_then(|v| f(&v)))
        .collect();
    Arc::new(values)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalog::QueryResult;
    use crate::format::{Format, render};

    fn eval(sql: &str) -> String {
        let ctx = SessionContext::new();
        register(&ctx);
        let runtime = tokio::runtime::Builder::new_current_thread()
            .build()
            .unwrap();
        let result = runtime
            .block_on(async {
                let df = ctx.sql(sql).await?;
                let schema = std::sync::Arc::new(df.schema().as_arrow().clone());
                let batches = df.collect().await?;
                Ok::<_, DataFusionError>(QueryResult { schema, batches })
            })
            .unwrap();
        render(&result, Format::Csv).unwrap()
    }

    #[test]
    fn circle_by_hand() {
        // (110, 105) r = 25: (130, 120) is at distance √(400 + 225) = 25 → outside (open);
        // (129, 119) at √(361 + 196) = 23.6 → inside.
        assert_eq!(
            eval(
                "SELECT in_circle(130, 120, 110, 105, 25) AS edge, \
                 in_circle(129.0, 119.0, 110, 105, 25) AS inside, \
                 in_circle(CAST(NULL AS DOUBLE), 1, 0, 0, 1) AS null_in"
            ),
            "edge,inside,null_in\nfalse,true,\n"
        );
    }

    #[test]
    fn ellipse_axes_lie_along_and_across_the_diagonal() {
        // Centre (125, 125), a = 15 along m1 = m2, b = 10 across. Moving 14 along the diagonal,
        // (125 + 14/√2, 125 + 14/√2) = (134.90, 134.90), is inside; the same 14 across it,
        // (134.90, 115.10), is outside; 9 across, (131.36, 118.64), is inside.
        assert_eq!(
            eval(
                "SELECT in_ellipse(134.8995, 134.8995, 125, 125, 15, 10) AS along, \
                 in_ellipse(134.8995, 115.1005, 125, 125, 15, 10) AS across, \
                 in_ellipse(131.364, 118.636, 125, 125, 15, 10) AS near"
            ),
            "along,across,near\ntrue,false,true\n"
        );
    }

    #[test]
    fn asimov_and_d_hh() {
        // Z_A(s = 10, b = 100, 0) = √(2((s+b) ln(1+s/b) − s)) = 0.9840.
        let z = eval("SELECT round(asimov_z(10, 100, 0), 4) AS z, asimov_z(1, 0, 0) AS undefined");
        assert_eq!(z, "z,undefined\n0.984,\n");
        // |120 − 1.04·100| / √(1 + 1.04²) = 16 / 1.44277 = 11.0897.
        assert_eq!(
            eval("SELECT round(d_hh(120, 100, 1.04), 4) AS d"),
            "d\n11.0897\n"
        );
    }
}
