//! Values across the boundary: Python's `set=` overrides (a dict, or the command line's
//! `key=value` strings) to the library's; the library's records (a summary, a resolved
//! experiment, a sweep's runs) to Python dicts and lists built here, no JSON text between; and
//! a run's trace to numpy arrays.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde::de::{DeserializeSeed, Deserializer, Error as DeError, MapAccess, SeqAccess, Visitor};
use serde::Serialize;

use shepherd::config::Experiment;
use shepherd::observe::Trace;
use shepherd::record::{Field, Values};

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

/// The scalar series of a run (a trace's, or a saved run's read back), under the names
/// `shepherd.Run` gives them: the one list of those names.
pub(crate) struct Series {
    pub t: Vec<f64>,
    pub v: Vec<f64>,
    pub target_distance: Vec<f64>,
    pub tracking_error: Vec<f64>,
    pub min_pair_distance: Vec<f64>,
    pub sliding: Vec<bool>,
}

/// Sets `series` into `arrays` as numpy arrays: `t`, `V`, `target_distance`,
/// `tracking_error`, `min_pair_distance`, `sliding`.
pub(crate) fn set_series(arrays: &Bound<'_, PyDict>, series: Series) -> PyResult<()> {
    let py = arrays.py();
    arrays.set_item("t", PyArray1::from_vec(py, series.t))?;
    arrays.set_item("V", PyArray1::from_vec(py, series.v))?;
    arrays.set_item(
        "target_distance",
        PyArray1::from_vec(py, series.target_distance),
    )?;
    arrays.set_item(
        "tracking_error",
        PyArray1::from_vec(py, series.tracking_error),
    )?;
    arrays.set_item(
        "min_pair_distance",
        PyArray1::from_vec(py, series.min_pair_distance),
    )?;
    arrays.set_item("sliding", PyArray1::from_vec(py, series.sliding))?;
    Ok(())
}

/// A run's samples as numpy arrays, one entry per sample: the [`Series`], and with states
/// `sheep` (S, N, 2), `targets` (S, K, 2), `shepherds` (S, M, 2), `target` and `shepherd`
/// (S, 2; the first's).
pub(crate) fn trace_arrays<'py>(
    py: Python<'py>,
    exp: &Experiment,
    trace: &Trace,
) -> PyResult<Bound<'py, PyDict>> {
    let arrays = PyDict::new(py);
    let s = trace.samples.len();
    let col = |f: &dyn Fn(&shepherd::observe::TracePoint) -> f64| {
        trace.samples.iter().map(f).collect::<Vec<f64>>()
    };
    set_series(
        &arrays,
        Series {
            t: col(&|p| p.t),
            v: col(&|p| p.v),
            target_distance: col(&|p| p.target_distance),
            tracking_error: col(&|p| p.tracking_error),
            min_pair_distance: col(&|p| p.min_pair_distance),
            sliding: trace
                .samples
                .iter()
                .map(|p| p.mode == shepherd::Mode::Sliding)
                .collect(),
        },
    )?;
    if !trace.states.is_empty() {
        // The layout says where everyone is in a state (no indexing by hand here).
        let l = shepherd::model::Layout::team(exp.n_sheep(), exp.n_shepherds());
        let targets: Vec<usize> = exp.team.targets.iter().map(|t| t.index).collect();
        let (n, m, k) = (l.n, l.m, targets.len());
        let mut sheep = Vec::with_capacity(s * n * 2);
        let mut tgt = Vec::with_capacity(s * k * 2);
        let mut shp = Vec::with_capacity(s * m * 2);
        for st in &trace.states {
            for i in 0..n {
                sheep.extend(l.sheep(st, i));
            }
            for &i in &targets {
                tgt.extend(l.sheep(st, i));
            }
            shp.extend_from_slice(l.shepherds(st));
        }
        set_positions(&arrays, [s, n, k, m], sheep, tgt, shp)?;
    }
    Ok(arrays)
}

/// Sets a run's positions from flat rows, `[samples, sheep, targets, shepherds]` long:
/// `sheep` (S, N, 2), `targets` (S, K, 2), `shepherds` (S, M, 2), and `target` and
/// `shepherd` (S, 2), the first target's and shepherd's (the one's). A run's trace and a
/// read-back recording alike.
pub(crate) fn set_positions(
    arrays: &Bound<'_, PyDict>,
    [s, n, k, m]: [usize; 4],
    sheep: Vec<f64>,
    targets: Vec<f64>,
    shepherds: Vec<f64>,
) -> PyResult<()> {
    let py = arrays.py();
    let first = |v: &[f64], per: usize| -> Vec<f64> {
        v.chunks(2 * per.max(1))
            .flat_map(|c| [c[0], c[1]])
            .collect()
    };
    let (tgt0, shp0) = (first(&targets, k), first(&shepherds, m));
    arrays.set_item("sheep", PyArray1::from_vec(py, sheep).reshape([s, n, 2])?)?;
    arrays.set_item("target", PyArray1::from_vec(py, tgt0).reshape([s, 2])?)?;
    arrays.set_item("shepherd", PyArray1::from_vec(py, shp0).reshape([s, 2])?)?;
    arrays.set_item(
        "targets",
        PyArray1::from_vec(py, targets).reshape([s, k, 2])?,
    )?;
    arrays.set_item(
        "shepherds",
        PyArray1::from_vec(py, shepherds).reshape([s, m, 2])?,
    )?;
    Ok(())
}

/// A saved run read back ([`shepherd::record::Recorded`]) as `shepherd.read` returns it:
/// the [`Series`], the positions (`sheep` only where the file holds them, else None),
/// `summary` (what the file tells of the run's summary) and `provenance` (an MCAP's: the
/// run's, less the command line).
pub(crate) fn saved_arrays<'py>(
    py: Python<'py>,
    r: shepherd::record::Recorded,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("summary", to_python(py, &r.summary())?)?;
    if let Some(p) = shepherd::provenance::Provenance::from_properties(&r.meta) {
        d.set_item("provenance", to_python(py, &p)?)?;
    }
    let (s, n) = (r.t.len(), r.sheep.first().map_or(0, Vec::len));
    let (k, m) = (
        r.targets.first().map_or(0, Vec::len),
        r.shepherds.first().map_or(0, Vec::len),
    );
    let flat = |rows: &[Vec<shepherd::model::Vec2>]| -> Vec<f64> {
        rows.iter().flatten().flatten().copied().collect()
    };
    let (sheep, targets, shepherds) = (flat(&r.sheep), flat(&r.targets), flat(&r.shepherds));
    let no_sheep = r.sheep.is_empty();
    set_series(
        &d,
        Series {
            t: r.t,
            v: r.v,
            target_distance: r.target_distance,
            tracking_error: r.tracking_error,
            min_pair_distance: r.min_pair_distance,
            sliding: r.sliding,
        },
    )?;
    set_positions(&d, [s, n, k, m], sheep, targets, shepherds)?;
    if no_sheep {
        d.set_item("sheep", py.None())?;
    }
    Ok(d)
}

/// A serialisable library value as the Python value its JSON would read as (`None`, `bool`,
/// `int`, `float`, `str`, `list`, `dict` with the keys in the struct's order), built here.
pub(crate) fn to_python<'py, T: Serialize>(
    py: Python<'py>,
    value: &T,
) -> PyResult<Bound<'py, PyAny>> {
    // Through serde's own encoding so that the Python value is, key for key and in order,
    // what `--json` prints; the text stays on this side of the boundary.
    let text = serde_json::to_string(value).expect("a library record serialises");
    let mut de = serde_json::Deserializer::from_str(&text);
    PyValue(py)
        .deserialize(&mut de)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
}

/// A table's values as Python rows: one dict per row, the columns in the file's order, each
/// field as its value (a number as `int` or `float`, a flag as `bool`, a varied key's TOML
/// text as what it stands for, an empty field as `None`).
pub(crate) fn table_rows<'py>(py: Python<'py>, values: &Values) -> PyResult<Bound<'py, PyList>> {
    let rows = PyList::empty(py);
    for row in &values.rows {
        let d = PyDict::new(py);
        for (name, field) in values.columns.iter().zip(row) {
            d.set_item(name, field_value(py, field)?)?;
        }
        rows.append(d)?;
    }
    Ok(rows)
}

fn field_value<'py>(py: Python<'py>, field: &Field) -> PyResult<Bound<'py, PyAny>> {
    Ok(match field {
        Field::Num(x) | Field::Sci(x) => x.into_pyobject(py)?.into_any(),
        Field::Int(n) => n.into_pyobject(py)?.into_any(),
        Field::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Field::Text(s) | Field::Quoted(s) => s.as_ref().into_pyobject(py)?.into_any(),
        Field::Toml(s) => match format!("v = {s}").parse::<toml::Table>() {
            Ok(t) => match t.get("v") {
                Some(toml::Value::Integer(i)) => i.into_pyobject(py)?.into_any(),
                Some(toml::Value::Float(f)) => f.into_pyobject(py)?.into_any(),
                Some(toml::Value::Boolean(b)) => b.into_pyobject(py)?.to_owned().into_any(),
                _ => field.to_string().into_pyobject(py)?.into_any(),
            },
            Err(_) => field.to_string().into_pyobject(py)?.into_any(),
        },
        Field::Empty => py.None().into_bound(py),
    })
}

/// Builds the Python value of what it deserialises.
struct PyValue<'py>(Python<'py>);

impl<'de, 'py> DeserializeSeed<'de> for PyValue<'py> {
    type Value = Bound<'py, PyAny>;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de, 'py> Visitor<'de> for PyValue<'py> {
    type Value = Bound<'py, PyAny>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a JSON value")
    }

    fn visit_unit<E: DeError>(self) -> Result<Self::Value, E> {
        Ok(self.0.None().into_bound(self.0))
    }

    fn visit_none<E: DeError>(self) -> Result<Self::Value, E> {
        self.visit_unit()
    }

    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }

    fn visit_bool<E: DeError>(self, v: bool) -> Result<Self::Value, E> {
        Ok(v.into_pyobject(self.0)
            .map_err(E::custom)?
            .to_owned()
            .into_any())
    }

    fn visit_i64<E: DeError>(self, v: i64) -> Result<Self::Value, E> {
        Ok(v.into_pyobject(self.0).map_err(E::custom)?.into_any())
    }

    fn visit_u64<E: DeError>(self, v: u64) -> Result<Self::Value, E> {
        Ok(v.into_pyobject(self.0).map_err(E::custom)?.into_any())
    }

    fn visit_f64<E: DeError>(self, v: f64) -> Result<Self::Value, E> {
        Ok(v.into_pyobject(self.0).map_err(E::custom)?.into_any())
    }

    fn visit_str<E: DeError>(self, v: &str) -> Result<Self::Value, E> {
        Ok(v.into_pyobject(self.0).map_err(E::custom)?.into_any())
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let list = PyList::empty(self.0);
        while let Some(x) = seq.next_element_seed(PyValue(self.0))? {
            list.append(x).map_err(A::Error::custom)?;
        }
        Ok(list.into_any())
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let d = PyDict::new(self.0);
        while let Some(k) = map.next_key::<String>()? {
            let v = map.next_value_seed(PyValue(self.0))?;
            d.set_item(k, v).map_err(A::Error::custom)?;
        }
        Ok(d.into_any())
    }
}
