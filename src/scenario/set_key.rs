//! The override a sweep applies to a scenario table before resolving it again: a dotted
//! key set to a value.

use super::validate::err;
use super::ScenarioError;
use std::path::Path;

/// Sets the dotted `key` of a scenario table to `value`, creating tables on the way
/// (used by sweeps; the result is resolved again, so a bad value gets the usual error).
pub fn set_key(
    path: &Path,
    table: &mut toml::Table,
    key: &str,
    value: toml::Value,
) -> Result<(), ScenarioError> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(err(
            path,
            format!("sweep.axis.key '{key}'"),
            "empty component in dotted key",
        ));
    }
    let mut t = table;
    for p in &parts[..parts.len() - 1] {
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry.as_table_mut().ok_or_else(|| {
            err(
                path,
                format!("sweep.axis.key '{key}'"),
                format!("'{p}' is not a table in the scenario"),
            )
        })?;
    }
    t.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}
