//! Scenario fields named by dotted path (`sensing.pixel_noise_px`,
//! `camera.controller_intrinsics.fx`): read and written in the scenario's TOML table
//! before it is parsed and validated, so a misspelled path is refused by the
//! scenario's own validation (unknown field), by field.

/// Set `path` to `value` in `table`, creating the tables on the way; why not when a
/// part of the path is a value that is not a table.
pub fn set(table: &mut toml::Table, path: &str, value: toml::Value) -> Result<(), String> {
    let parts = split(path)?;
    let (last, tables) = parts.split_last().expect("split gives at least one part");
    let mut at = table;
    for (n, part) in tables.iter().enumerate() {
        let entry = at
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        at = match entry {
            toml::Value::Table(t) => t,
            _ => {
                return Err(format!(
                    "`{path}`: `{}` is a value, not a table",
                    parts[..=n].join(".")
                ))
            }
        };
    }
    at.insert(last.to_string(), value);
    Ok(())
}

/// The value at `path` in `table`.
pub fn get<'a>(table: &'a toml::Table, path: &str) -> Result<&'a toml::Value, String> {
    let parts = split(path)?;
    let mut at: Option<&toml::Value> = None;
    for (n, part) in parts.iter().enumerate() {
        let t = match at {
            None => table,
            Some(toml::Value::Table(t)) => t,
            Some(_) => {
                return Err(format!(
                    "`{path}`: `{}` is a value, not a table",
                    parts[..n].join(".")
                ))
            }
        };
        at =
            Some(t.get(*part).ok_or_else(|| {
                format!("`{path}`: the scenario has no `{}`", parts[..=n].join("."))
            })?);
    }
    Ok(at.expect("at least one part"))
}

/// The number at `path` (a TOML float or integer).
pub fn number(table: &toml::Table, path: &str) -> Result<f64, String> {
    match get(table, path)? {
        toml::Value::Float(x) => Ok(*x),
        toml::Value::Integer(i) => Ok(*i as f64),
        v => Err(format!("`{path}` is {}, not a number", v.type_str())),
    }
}

fn split(path: &str) -> Result<Vec<&str>, String> {
    let parts: Vec<&str> = path.split('.').collect();
    if parts.iter().any(|p| p.trim().is_empty() || p.trim() != *p) {
        return Err(format!(
            "`{path}` is not a dotted path of field names (e.g. `sensing.pixel_noise_px`)"
        ));
    }
    Ok(parts)
}

/// A scalar value as a trials-file column shows it: strings bare, numbers as Rust
/// prints them; `None` for arrays, tables and dates, and for text that would break a
/// CSV column (commas, quotes, line breaks).
pub fn column_text(v: &toml::Value) -> Option<String> {
    let s = match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(x) => x.to_string(),
        toml::Value::Boolean(b) => b.to_string(),
        _ => return None,
    };
    (!s.is_empty() && !s.contains([',', '"', '\n', '\r'])).then_some(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_and_get_by_dotted_path() {
        let mut t: toml::Table = toml::from_str("[sensing]\nkind = \"projected\"\nx = 1").unwrap();
        set(&mut t, "sensing.pixel_noise_px", toml::Value::Float(0.5)).unwrap();
        set(
            &mut t,
            "camera.controller_intrinsics.fx",
            toml::Value::Integer(400),
        )
        .unwrap();
        assert_eq!(number(&t, "sensing.pixel_noise_px").unwrap(), 0.5);
        assert_eq!(
            number(&t, "camera.controller_intrinsics.fx").unwrap(),
            400.0
        );
        let e = set(&mut t, "sensing.kind.deep", toml::Value::Float(1.0)).unwrap_err();
        assert!(e.contains("`sensing.kind` is a value"), "{e}");
        let e = number(&t, "sensing.nothing").unwrap_err();
        assert!(e.contains("no `sensing.nothing`"), "{e}");
        assert!(number(&t, "sensing.kind")
            .unwrap_err()
            .contains("not a number"));
        assert!(set(&mut t, "a..b", toml::Value::Float(1.0)).is_err());
    }

    #[test]
    fn column_texts() {
        assert_eq!(column_text(&toml::Value::Float(0.1)).unwrap(), "0.1");
        assert_eq!(column_text(&toml::Value::Integer(3)).unwrap(), "3");
        assert_eq!(
            column_text(&toml::Value::String("auto".into())).unwrap(),
            "auto"
        );
        assert!(column_text(&toml::Value::String("a,b".into())).is_none());
        assert!(column_text(&toml::Value::Array(vec![])).is_none());
    }
}
