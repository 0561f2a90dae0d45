//! Conversions: a Python dict into a TOML table (a scene given as a dict reads as the TOML
//! text of the same keys, so it is checked as a scene file is), and serde values (the
//! library's results) into plain Python objects.

use crate::errors::value_error;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// `obj` as a TOML value; `key` names it in errors. `None` values of a dict are left out
/// (TOML has no null: the key takes its default).
pub fn to_toml(obj: &Bound<'_, PyAny>, key: &str) -> PyResult<Option<toml::Value>> {
    if obj.is_none() {
        return Ok(None);
    }
    if obj.is_instance_of::<PyBool>() {
        return Ok(Some(toml::Value::Boolean(obj.extract()?)));
    }
    if obj.is_instance_of::<PyInt>() {
        let x: i64 = obj
            .extract()
            .map_err(|_| value_error(key, "an integer beyond 64 bits"))?;
        return Ok(Some(toml::Value::Integer(x)));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(Some(toml::Value::Float(obj.extract()?)));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(Some(toml::Value::String(obj.extract()?)));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in d.iter() {
            let name: String = k
                .extract()
                .map_err(|_| value_error(key, "a key that is not a string"))?;
            let dotted = if key.is_empty() {
                name.clone()
            } else {
                format!("{key}.{name}")
            };
            if let Some(v) = to_toml(&v, &dotted)? {
                table.insert(name, v);
            }
        }
        return Ok(Some(toml::Value::Table(table)));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for v in obj.try_iter()? {
            if let Some(v) = to_toml(&v?, key)? {
                items.push(v);
            }
        }
        return Ok(Some(toml::Value::Array(items)));
    }
    // numpy scalars and anything else that is a number
    if let Ok(x) = obj.extract::<f64>() {
        return Ok(Some(toml::Value::Float(x)));
    }
    Err(value_error(
        key,
        format!(
            "a value of type {} (a scene holds numbers, strings, booleans, lists and dicts)",
            obj.get_type().name()?
        ),
    ))
}

/// A serde JSON value as plain Python objects (dict, list, float, int, str, bool, None).
pub fn from_json<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for x in items {
                list.append(from_json(py, x)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let d = PyDict::new(py);
            for (k, x) in map {
                d.set_item(k, from_json(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// Any serde value as plain Python objects (through JSON: a NaN becomes None).
pub fn to_python<'py, T: serde::Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let json = serde_json::to_value(v)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    from_json(py, &json)
}

/// A plain Python object (dicts, lists, numbers, strings) as a serde value of type `T`;
/// `name` names it in the error.
pub fn from_python<T: serde::de::DeserializeOwned>(
    obj: &Bound<'_, PyAny>,
    name: &str,
) -> PyResult<T> {
    let json = to_json(obj, name)?;
    serde_json::from_value(json).map_err(|e| value_error(name, e))
}

fn to_json(obj: &Bound<'_, PyAny>, key: &str) -> PyResult<serde_json::Value> {
    use serde_json::Value;
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if obj.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        let x: i64 = obj.extract()?;
        return Ok(Value::from(x));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(Value::String(obj.extract()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut map = serde_json::Map::new();
        for (k, v) in d.iter() {
            let name: String = k.extract()?;
            map.insert(name, to_json(&v, key)?);
        }
        return Ok(Value::Object(map));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for v in obj.try_iter()? {
            items.push(to_json(&v?, key)?);
        }
        return Ok(Value::Array(items));
    }
    if let Ok(x) = obj.extract::<f64>() {
        return Ok(serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number));
    }
    Err(value_error(key, "a value that is not plain data"))
}
