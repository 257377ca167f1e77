//! `hh4b describe [TYPE]`: the module types, or one type's parameters (its own and the
//! framework's keys it takes) with type, default and doc.

use anyhow::{Result, bail};
use hh4b_framework::config::framework_keys;
use hh4b_framework::report::Table;

/// `hh4b describe ...`.
pub fn describe(name: Option<&str>) -> Result<()> {
    let registry = hh4b_modules::registry();
    let Some(name) = name else {
        let mut t = Table::new(&["type", "kind", "what it does"]);
        for m in registry.types() {
            t.row(vec![
                m.name.to_string(),
                m.kind.to_string(),
                m.summary.to_string(),
            ]);
        }
        print!("{}", t.render());
        return Ok(());
    };
    let Some(m) = registry.get(name) else {
        bail!("{}", registry.unknown_type_message(name))
    };
    println!("{} ({}): {}\n", m.name, m.kind, m.summary);
    let mut t = Table::new(&["parameter", "type", "default", "doc"]);
    for p in m.params().into_iter().chain(framework_keys(m.kind)) {
        let default = if p.required {
            "(required)".to_string()
        } else {
            p.default.unwrap_or_else(|| "none".into())
        };
        t.row(vec![p.name, p.type_desc, default, p.doc]);
    }
    print!("{}", t.render());
    Ok(())
}
