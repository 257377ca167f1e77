//! Job configs that the binary makes for its own one-off jobs (`generate`, `fit-masses`),
//! built as TOML values rather than formatted text, so that no path or name needs quoting.

use toml::{Table, Value};

/// A TOML table of `(key, value)` pairs, in order.
pub fn table<const N: usize>(pairs: [(&str, Value); N]) -> Value {
    Value::Table(
        pairs
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect::<Table>(),
    )
}

/// A string value.
pub fn string(s: impl Into<String>) -> Value {
    Value::String(s.into())
}

/// An array of strings.
pub fn strings<S: Into<String>>(items: impl IntoIterator<Item = S>) -> Value {
    Value::Array(items.into_iter().map(|s| string(s)).collect())
}

/// An integer value.
pub fn int(n: u64) -> Value {
    Value::Integer(n.min(i64::MAX as u64) as i64)
}

/// A one-off job's output file as (the job's output directory, the file's name in it).
pub fn output_place(output: &std::path::Path) -> anyhow::Result<(std::path::PathBuf, String)> {
    use anyhow::Context;
    let name = output
        .file_name()
        .with_context(|| format!("{}: not a file name", output.display()))?
        .to_string_lossy()
        .into_owned();
    let dir = output
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    Ok((dir.to_path_buf(), name))
}

/// The document, as `Config::from_table` takes it.
pub fn document(value: Value) -> Table {
    match value {
        Value::Table(t) => t,
        _ => Table::new(),
    }
}
