//! `--set NAME=VALUE` on a scenario's model fields: a dotted TOML path (array elements by index,
//! switches by 0 / 1, sections the file leaves out created), applied to the file's text, then
//! parsed and validated again, so every error names the parameter.

use super::{LoadedScenario, Scenario, ScenarioError, validate};

/// A copy of `loaded` with numeric fields replaced, given as dotted TOML paths. Unknown paths
/// and values out of range are errors naming the parameter. This is for the model's fields; a
/// run's tunable parameters (gains, gamma, k_e, ...) are set on its `Params` instead
/// (`Simulation::with_overrides` sends each name the right way, by `tuning::resolve`).
pub fn with_overrides(loaded: &LoadedScenario, overrides: &[(String, f64)]) -> Result<LoadedScenario, ScenarioError> {
    let invalid = |field: &str, message: String| ScenarioError::Parameter {
        file: loaded.source_name.clone(),
        field: field.to_string(),
        message,
    };
    let table: toml::Table = loaded.text.parse().map_err(|e: toml::de::Error| ScenarioError::Parse {
        file: loaded.source_name.clone(),
        message: e.to_string(),
    })?;
    let mut root = toml::Value::Table(table);
    for (name, value) in overrides {
        set_one(&mut root, name, *value).map_err(|message| invalid(name, message))?;
    }
    let text = toml::to_string(&root).map_err(|e| invalid("", e.to_string()))?;
    let scenario: Scenario = toml::from_str(&text).map_err(|e| {
        let names: Vec<&str> = overrides.iter().map(|(n, _)| n.as_str()).collect();
        invalid(
            &names.join(", "),
            format!("not a valid scenario with these parameters: {}", e.message()),
        )
    })?;
    let out = LoadedScenario {
        scenario,
        source_name: loaded.source_name.clone(),
        base_dir: loaded.base_dir.clone(),
        text,
    };
    validate(&out).map_err(|e| match e {
        ScenarioError::Invalid { field, message, .. } => ScenarioError::Parameter {
            file: loaded.source_name.clone(),
            field,
            message,
        },
        other => other,
    })?;
    Ok(out)
}

/// Sets the dotted path `name` of the document `root` to `value`; the error is the message.
fn set_one(root: &mut toml::Value, name: &str, value: f64) -> Result<(), String> {
    let parts: Vec<&str> = name.split('.').collect();
    let Some((last, parents)) = parts.split_last() else {
        return Err("empty parameter name".into());
    };
    // Walk tables by key and arrays by index (`robot.initial_tip_m.2`).
    let mut slot: &mut toml::Value = root;
    for p in parents {
        slot = descend(slot, p)?;
    }
    let current = match slot {
        toml::Value::Table(t) => t.get(*last).cloned(),
        toml::Value::Array(a) => match last.parse::<usize>().ok().and_then(|i| a.get(i)) {
            Some(v) => Some(v.clone()),
            None => return Err(format!("'{last}' is not an index of this array (0..{})", a.len())),
        },
        _ => unreachable!("descended into a scalar"),
    };
    let new_value = converted(current, value)?;
    match slot {
        toml::Value::Table(t) => {
            t.insert((*last).to_string(), new_value);
        }
        toml::Value::Array(a) => {
            // The index was checked when `current` was read.
            if let Some(v) = last.parse::<usize>().ok().and_then(|i| a.get_mut(i)) {
                *v = new_value;
            }
        }
        _ => unreachable!("descended into a scalar"),
    }
    Ok(())
}

/// The table or array under key or index `p` of `slot` (a table or an array).
fn descend<'v>(slot: &'v mut toml::Value, p: &str) -> Result<&'v mut toml::Value, String> {
    match slot {
        toml::Value::Table(t) => {
            let keys = t.keys().cloned().collect::<Vec<_>>().join(", ");
            // A section the file leaves out (e.g. `[hardware]`) is created; the parsed
            // scenario then says whether such a section exists.
            let v = t
                .entry(p.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            match v {
                toml::Value::Table(_) | toml::Value::Array(_) => Ok(v),
                _ => Err(format!(
                    "unknown parameter: '{p}' is a value, not a table or array (keys here: {keys})"
                )),
            }
        }
        toml::Value::Array(a) => {
            let len = a.len();
            match p.parse::<usize>().ok().and_then(|i| a.get_mut(i)) {
                Some(v @ (toml::Value::Table(_) | toml::Value::Array(_))) => Ok(v),
                Some(_) => Err(format!(
                    "unknown parameter: element {p} is a value, not a table or array"
                )),
                None => Err(format!("'{p}' is not an index of this array (0..{len})")),
            }
        }
        // The walk only ever descends into tables and arrays (both arms above check).
        _ => unreachable!("descended into a scalar"),
    }
}

/// `value` as the TOML type of the value it replaces (`current`, None where the key is absent).
fn converted(current: Option<toml::Value>, value: f64) -> Result<toml::Value, String> {
    match current {
        Some(toml::Value::Float(_)) => Ok(toml::Value::Float(value)),
        // An absent key takes the narrowest type: integral values as integers (which serde
        // also accepts for float fields), others as floats.
        None | Some(toml::Value::Integer(_)) if value.fract() == 0.0 && value.abs() <= 9.0e15 => {
            // Checked: an exact integer within i64's range.
            Ok(toml::Value::Integer(value as i64))
        }
        None => Ok(toml::Value::Float(value)),
        Some(toml::Value::Integer(_)) => Err(format!("{value} is not an integer, which this parameter needs")),
        // A switch: 0 is false, 1 is true.
        Some(toml::Value::Boolean(_)) if value == 0.0 || value == 1.0 => Ok(toml::Value::Boolean(value == 1.0)),
        Some(toml::Value::Boolean(_)) => Err(format!("is a switch: give 0 (off) or 1 (on), not {value}")),
        Some(other) => Err(format!("is a {}, not a number", other.type_str())),
    }
}
