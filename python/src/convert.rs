//! Python values to the library's: `set=` overrides (a dict, or the command line's
//! `key=value` strings) as TOML values.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::ConfigError;

/// `--set`-style overrides from a dict {"section.key": value}, or from "section.key=value"
/// strings as the command line takes them (one, or a list or tuple of them).
pub(crate) fn overrides(set: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<String>> {
    let mut out = Vec::new();
    let Some(set) = set else {
        return Ok(out);
    };
    let bad = |v: &Bound<'_, PyAny>| {
        ConfigError::new_err(format!(
            "set: give a dict {{\"model.K1\": 3.0}} or \"key=value\" strings, got {}",
            v.repr().map_or_else(|_| "?".into(), |r| r.to_string())
        ))
    };
    // A string is checked as `--set` is: Experiment::load parses it (Override::parse).
    let raw = |v: &Bound<'_, PyAny>| v.extract::<String>().map_err(|_| bad(v));
    if let Ok(d) = set.cast::<PyDict>() {
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                ConfigError::new_err(format!(
                    "set: keys must be strings like \"model.K1\", got {k}"
                ))
            })?;
            let value =
                to_toml(&v).map_err(|why| ConfigError::new_err(format!("set: {key}: {why}")))?;
            out.push(format!("{key}={value}"));
        }
    } else if set.is_instance_of::<pyo3::types::PyString>() {
        out.push(raw(set)?);
    } else if set.is_instance_of::<pyo3::types::PyList>()
        || set.is_instance_of::<pyo3::types::PyTuple>()
    {
        for v in set.try_iter()? {
            out.push(raw(&v?)?);
        }
    } else {
        return Err(bad(set));
    }
    Ok(out)
}

/// A Python value as a TOML value.
pub(crate) fn to_toml(v: &Bound<'_, PyAny>) -> Result<toml::Value, String> {
    use toml::Value;
    if v.is_none() {
        return Err("None has no TOML form".into());
    }
    // A numpy scalar (np.int64 from np.arange, np.float64, np.bool_) as the Python number it
    // holds: np.int64 is no Python int, and read as a float it would be refused by an
    // integer key. Arrays (they have a length) are sequences, below.
    let numpy = v.get_type().module().is_ok_and(|m| m == "numpy");
    if numpy && !v.hasattr("__len__").unwrap_or(true) {
        if let Ok(item) = v.call_method0("item") {
            return to_toml(&item);
        }
    }
    if let Ok(b) = v.cast::<pyo3::types::PyBool>() {
        return Ok(Value::Boolean(b.is_true()));
    }
    if let Ok(i) = v.cast::<pyo3::types::PyInt>() {
        return i
            .extract::<i64>()
            .map(Value::Integer)
            .map_err(|e| e.to_string());
    }
    if let Ok(f) = v.extract::<f64>() {
        if v.cast::<pyo3::types::PyString>().is_err() {
            return Ok(Value::Float(f));
        }
    }
    if let Ok(s) = v.extract::<String>() {
        return Ok(Value::String(s));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, x) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| "table keys must be strings".to_string())?;
            t.insert(k, to_toml(&x)?);
        }
        return Ok(Value::Table(t));
    }
    if let Ok(it) = v.try_iter() {
        let mut a = Vec::new();
        for x in it {
            a.push(to_toml(&x.map_err(|e| e.to_string())?)?);
        }
        return Ok(Value::Array(a));
    }
    Err(format!(
        "{} has no TOML form",
        v.get_type().name().map_or("?".into(), |n| n.to_string())
    ))
}
