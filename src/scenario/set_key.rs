//! The override a sweep or a population applies to a scenario table before resolving it
//! again: a dotted key set to a value.

use super::validate::err;
use super::ScenarioError;
use std::path::Path;

/// Sets the dotted `key` of a scenario table to `value`, creating tables on the way
/// (used by sweeps; the result is resolved again, so a bad value gets the usual error).
/// A component may index an array of tables that the file already has, as errors name
/// its entries: `patient.behaviours[0].peak_nm`.
pub fn set_key(
    path: &Path,
    table: &mut toml::Table,
    key: &str,
    value: toml::Value,
) -> Result<(), ScenarioError> {
    set_key_at(path, table, key, value, "sweep.axis.key")
}

/// One component of a dotted key: a table key, or an index into an array.
enum Step<'a> {
    Key(&'a str),
    Index(usize),
}

fn steps(key: &str) -> Result<Vec<Step<'_>>, String> {
    let mut out = Vec::new();
    for part in key.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if name.is_empty() {
            return Err("empty component in dotted key".into());
        }
        out.push(Step::Key(name));
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .filter(|_| rest.starts_with('['))
                .ok_or_else(|| format!("'{part}': an index is written [N]"))?;
            let n = rest[1..close]
                .parse::<usize>()
                .map_err(|_| format!("'{part}': '{}' is not an index", &rest[1..close]))?;
            out.push(Step::Index(n));
            rest = &rest[close + 1..];
        }
    }
    Ok(out)
}

/// [`set_key`], its errors naming `at` (the scenario key that holds the dotted key, such
/// as `population.parameter[2].key`).
pub fn set_key_at(
    path: &Path,
    table: &mut toml::Table,
    key: &str,
    value: toml::Value,
    at: &str,
) -> Result<(), ScenarioError> {
    let fail = |reason: String| err(path, format!("{at} '{key}'"), reason);
    let steps = steps(key).map_err(fail)?;
    let mut root = toml::Value::Table(std::mem::take(table));
    let result = (|| {
        let mut cur = &mut root;
        let mut walked = String::new();
        for (i, step) in steps.iter().enumerate() {
            let last = i + 1 == steps.len();
            cur = match step {
                Step::Key(k) => {
                    let t = cur.as_table_mut().ok_or_else(|| {
                        fail(format!("'{walked}' is not a table in the scenario"))
                    })?;
                    if last {
                        t.insert(k.to_string(), value);
                        return Ok(());
                    }
                    if !walked.is_empty() {
                        walked.push('.');
                    }
                    walked.push_str(k);
                    t.entry(k.to_string())
                        .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                }
                Step::Index(n) => {
                    let a = cur.as_array_mut().ok_or_else(|| {
                        fail(format!("'{walked}' is not an array in the scenario"))
                    })?;
                    let len = a.len();
                    let slot = a.get_mut(*n).ok_or_else(|| {
                        fail(format!(
                            "'{walked}' has {len} entries in the scenario, so no [{n}]"
                        ))
                    })?;
                    if last {
                        *slot = value;
                        return Ok(());
                    }
                    walked.push_str(&format!("[{n}]"));
                    slot
                }
            };
        }
        Ok(())
    })();
    if let toml::Value::Table(t) = root {
        *table = t;
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indexes_arrays_of_tables_and_refuses_what_is_not_there() {
        let p = Path::new("s.toml");
        let mut t: toml::Table =
            "[patient]\nmass_kg = 75.0\n[[patient.behaviours]]\npeak_nm = 4.0\n"
                .parse()
                .unwrap();
        set_key_at(p, &mut t, "patient.behaviours[0].peak_nm", 6.5.into(), "k").unwrap();
        set_key_at(p, &mut t, "joints.elbow.q0_rad", 1.0.into(), "k").unwrap();
        assert_eq!(
            t["patient"]["behaviours"][0]["peak_nm"].as_float(),
            Some(6.5)
        );
        assert_eq!(t["joints"]["elbow"]["q0_rad"].as_float(), Some(1.0));
        for (key, says) in [
            ("patient.behaviours[1].peak_nm", "has 1 entries"),
            ("patient.mass_kg[0]", "'patient.mass_kg' is not an array"),
            ("patient.mass_kg.x", "'patient.mass_kg' is not a table"),
            ("patient.behaviours[x]", "not an index"),
            ("patient..x", "empty component"),
        ] {
            let e =
                set_key_at(p, &mut t, key, 1.0.into(), "population.parameter[0].key").unwrap_err();
            assert!(e.reason.contains(says), "{key}: {e}");
            assert_eq!(e.key, format!("population.parameter[0].key '{key}'"));
        }
        // The table survives a refused key.
        assert_eq!(t["patient"]["mass_kg"].as_float(), Some(75.0));
    }
}
