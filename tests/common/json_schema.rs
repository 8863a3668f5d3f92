//! A JSON-schema validator for the recordings' messages: the keywords the published
//! Foxglove schemas and the project's own embedded schemas use.

use serde_json::Value;

/// Validate `value` against the JSON-schema keywords the published schemas use
/// (`type`, `properties`, `required`, `items`, `minItems`, `maxItems`, `minimum`,
/// `maximum`, `oneOf` of `const`s, `contentEncoding: base64`).
pub fn validate(schema: &Value, value: &Value, at: &str) -> Result<(), String> {
    if let Some(options) = schema.get("oneOf").and_then(Value::as_array) {
        let matching = options
            .iter()
            .filter(|o| validate(o, value, at).is_ok())
            .count();
        if matching != 1 {
            return Err(format!("{at}: {value} matches {matching} of oneOf"));
        }
    }
    if let Some(c) = schema.get("const") {
        if c != value {
            return Err(format!("{at}: {value} is not {c}"));
        }
    }
    if let Some(n) = schema.get("minimum").and_then(Value::as_f64) {
        if value.as_f64().is_some_and(|v| v < n) {
            return Err(format!("{at}: {value} < {n}"));
        }
    }
    if let Some(n) = schema.get("maximum").and_then(Value::as_f64) {
        if value.as_f64().is_some_and(|v| v > n) {
            return Err(format!("{at}: {value} > {n}"));
        }
    }
    match schema.get("type").and_then(Value::as_str) {
        Some("object") => {
            let obj = value.as_object().ok_or(format!("{at}: not an object"))?;
            for r in schema["required"].as_array().into_iter().flatten() {
                let key = r.as_str().unwrap();
                if !obj.contains_key(key) {
                    return Err(format!("{at}: missing required field `{key}`"));
                }
            }
            let props = schema.get("properties").and_then(Value::as_object);
            for (k, v) in obj {
                let s = props
                    .and_then(|p| p.get(k))
                    .ok_or(format!("{at}: field `{k}` not in the schema"))?;
                validate(s, v, &format!("{at}.{k}"))?;
            }
        }
        Some("array") => {
            let arr = value.as_array().ok_or(format!("{at}: not an array"))?;
            let n = arr.len() as u64;
            if schema
                .get("minItems")
                .and_then(Value::as_u64)
                .is_some_and(|m| n < m)
            {
                return Err(format!("{at}: {n} items, fewer than minItems"));
            }
            if schema
                .get("maxItems")
                .and_then(Value::as_u64)
                .is_some_and(|m| n > m)
            {
                return Err(format!("{at}: {n} items, more than maxItems"));
            }
            if let Some(items) = schema.get("items") {
                for (i, v) in arr.iter().enumerate() {
                    validate(items, v, &format!("{at}[{i}]"))?;
                }
            }
        }
        Some("number") if !value.is_number() => return Err(format!("{at}: not a number")),
        Some("integer") if !(value.is_u64() || value.is_i64()) => {
            return Err(format!("{at}: not an integer"))
        }
        Some("string") => {
            let s = value.as_str().ok_or(format!("{at}: not a string"))?;
            if schema.get("contentEncoding").and_then(Value::as_str) == Some("base64")
                && servocell::foxglove::base64_decode(s).is_none()
            {
                return Err(format!("{at}: not base64"));
            }
        }
        Some("boolean") if !value.is_boolean() => return Err(format!("{at}: not a boolean")),
        _ => {}
    }
    Ok(())
}

/// Foxglove's published JSON schema of `name` (`foxglove.SceneUpdate` →
/// `tests/data/foxglove_schemas/SceneUpdate.json`, vendored with its licence).
pub fn published(name: &str) -> Value {
    let file = name.strip_prefix("foxglove.").expect("a foxglove schema");
    let path = super::root()
        .join("tests/data/foxglove_schemas")
        .join(format!("{file}.json"));
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (a schema not vendored?)", path.display()));
    serde_json::from_str(&text).unwrap()
}
