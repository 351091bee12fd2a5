//! Arguments as Python gives them, checked here so that every fault is a `formcage.Error`
//! naming the parameter: integers, numbers, strs and paths taken as any Python object
//! (pyo3's own conversions would raise OverflowError for `seed=-1` and TypeError for
//! `nx=2.5` or `finger_radius="1"`, naming no parameter), and the library's messages with
//! the command line's flags spelt as this package's keywords. A value's range (NaN, a
//! negative radius) is the library's check where it names the quantity (the CLI's message),
//! this module's otherwise.

use std::path::PathBuf;

use pyo3::exceptions::PyOverflowError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyString};

use crate::invalid;

/// The integer `obj` (a Python int or anything with `__index__`, numpy's integers
/// included; not a bool, not a float) given for the parameter `name`.
pub(crate) fn int(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<i128> {
    let type_name = || {
        obj.get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_else(|_| "?".into())
    };
    if obj.is_instance_of::<PyBool>() {
        return Err(invalid(format!("{name} must be an integer, got a bool")));
    }
    // operator.index: the int itself, or that of a numpy integer (not of a float).
    let index = obj
        .py()
        .import("operator")?
        .call_method1("index", (obj,))
        .map_err(|_| {
            invalid(format!(
                "{name} must be an integer, got {} {}",
                type_name(),
                repr(obj)
            ))
        })?;
    index
        .extract::<i128>()
        .map_err(|_| invalid(format!("{name} = {} is out of range", repr(&index))))
}

fn repr(obj: &Bound<'_, PyAny>) -> String {
    obj.repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// `obj`'s type and repr, "str 'abc'", for a message.
pub(crate) fn what(obj: &Bound<'_, PyAny>) -> String {
    let ty = obj
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into());
    format!("{ty} {}", repr(obj))
}

/// The real number `obj` (a Python int or float, a numpy scalar, anything with
/// `__float__`; not a bool, not a str) given for the parameter `name`. Its range (NaN,
/// infinities, sign) is the caller's check.
pub(crate) fn number(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    if obj.is_instance_of::<PyBool>() {
        return Err(invalid(format!("{name} must be a number, got a bool")));
    }
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() {
        return Err(invalid(format!(
            "{name} must be a number, got {}",
            what(obj)
        )));
    }
    obj.extract::<f64>().map_err(|e| {
        if e.is_instance_of::<PyOverflowError>(obj.py()) {
            invalid(format!("{name} = {} is out of range", repr(obj)))
        } else {
            invalid(format!("{name} must be a number, got {}", what(obj)))
        }
    })
}

/// An optional number: None stays None (the parameter's default).
pub(crate) fn number_opt(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<f64>> {
    obj.filter(|o| !o.is_none())
        .map(|o| number(o, name))
        .transpose()
}

/// A number whose None is `default`.
pub(crate) fn number_or(obj: Option<&Bound<'_, PyAny>>, name: &str, default: f64) -> PyResult<f64> {
    Ok(number_opt(obj, name)?.unwrap_or(default))
}

/// The str `obj` given for the parameter `name`.
pub(crate) fn text(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    let s = obj
        .cast::<PyString>()
        .map_err(|_| invalid(format!("{name} must be a str, got {}", what(obj))))?;
    s.to_cow()
        .map(|c| c.into_owned())
        .map_err(|_| invalid(format!("{name} is not valid text (a lone surrogate)")))
}

/// An optional str: None stays None (the parameter's default).
pub(crate) fn text_opt(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<String>> {
    obj.filter(|o| !o.is_none())
        .map(|o| text(o, name))
        .transpose()
}

/// A str whose None is `default`.
pub(crate) fn text_or(
    obj: Option<&Bound<'_, PyAny>>,
    name: &str,
    default: &str,
) -> PyResult<String> {
    Ok(text_opt(obj, name)?.unwrap_or_else(|| default.to_string()))
}

/// The file path `obj` (a str or an `os.PathLike` such as pathlib.Path; bytes as
/// os.fsdecode reads them) given for the parameter `name`. An empty path and a folder are
/// refused here; a file that cannot be opened is the library's error (`file_err` puts the
/// parameter's name first).
pub(crate) fn path(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<PathBuf> {
    let bad = || {
        invalid(format!(
            "{name} must be a path (a str or os.PathLike), got {}",
            what(obj)
        ))
    };
    let os = obj.py().import("os")?;
    let fs = os.call_method1("fspath", (obj,)).map_err(|_| bad())?;
    let text = os.call_method1("fsdecode", (&fs,)).map_err(|_| bad())?;
    let p: PathBuf = text.extract().map_err(|_| bad())?;
    if p.as_os_str().is_empty() {
        return Err(invalid(format!("{name} is an empty path")));
    }
    if p.is_dir() {
        return Err(invalid(format!(
            "{name}: {} is a folder, not a file",
            p.display()
        )));
    }
    Ok(p)
}

/// An optional path: None stays None.
pub(crate) fn path_opt(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<PathBuf>> {
    obj.filter(|o| !o.is_none())
        .map(|o| path(o, name))
        .transpose()
}

/// An optional integer argument, `default` when None.
pub(crate) fn int_or(obj: Option<&Bound<'_, PyAny>>, name: &str, default: i128) -> PyResult<i128> {
    obj.map_or(Ok(default), |o| int(o, name))
}

/// A count of samples (`nx`, `ntheta`): a positive integer. (The grid's own lower bounds,
/// such as nx >= 2, are the library's checks, with the command line's messages.)
pub(crate) fn positive(n: i128, name: &str) -> PyResult<usize> {
    if n < 1 {
        return Err(invalid(format!("{name} = {n} must be a positive integer")));
    }
    usize::try_from(n).map_err(|_| invalid(format!("{name} = {n} is too large")))
}

/// A count that may be 0 (plan's `verify`).
pub(crate) fn non_negative(n: i128, name: &str) -> PyResult<usize> {
    if n < 0 {
        return Err(invalid(format!(
            "{name} = {n} must be a non-negative integer"
        )));
    }
    usize::try_from(n).map_err(|_| invalid(format!("{name} = {n} is too large")))
}

/// An integer within i64, for the job layer's own checks (`max_basins`, `starts`,
/// `basins`: "must be at least 1").
pub(crate) fn small(n: i128, name: &str) -> PyResult<i64> {
    i64::try_from(n).map_err(|_| invalid(format!("{name} = {n} is too large")))
}

/// A seed: 0 to 2^64 - 1.
pub(crate) fn seed(n: i128, name: &str) -> PyResult<u64> {
    u64::try_from(n).map_err(|_| {
        invalid(format!(
            "{name} = {n} must be an integer from 0 to {}",
            u64::MAX
        ))
    })
}

/// Phrases of the library's messages that advise a command-line flag, as this package
/// says them (the flags without a Python counterpart dropped).
const PHRASES: &[(&str, &str)] = &[
    (", or import each with import --all", ""),
    (
        "--loop largest, --loop N or --loop HANDLE",
        "loop=\"largest\", loop=N or loop=\"HANDLE\"",
    ),
    ("with --loop N", "with loop=N"),
    ("with --units", "with load_part(..., units=...)"),
    ("(--layer)", "(layer=)"),
];

/// `message` with the command line's flags as this package's keywords: the phrases above,
/// then any other `--some-flag VALUE must ...` as `some_flag = VALUE must ...` and any other
/// `--some-flag` as `some_flag`.
pub(crate) fn for_python(message: &str) -> String {
    let mut s = message.to_string();
    for (flag, keyword) in PHRASES {
        s = s.replace(flag, keyword);
    }
    let mut out = String::with_capacity(s.len());
    let mut rest = s.as_str();
    while let Some(at) = rest.find("--") {
        let (before, after) = rest.split_at(at);
        out.push_str(before);
        let name_len = after[2..]
            .find(|c: char| !(c.is_ascii_lowercase() || c == '-'))
            .unwrap_or(after.len() - 2);
        let prev_ok = before.chars().last().is_none_or(|c| !c.is_alphanumeric());
        if name_len == 0 || !prev_ok || !after.as_bytes()[2].is_ascii_lowercase() {
            out.push_str("--");
            rest = &after[2..];
            continue;
        }
        let name = after[2..2 + name_len]
            .trim_end_matches('-')
            .replace('-', "_");
        let tail = &after[2 + name_len..];
        // `--dv -1 must`: a value, then "must".
        let value = tail.strip_prefix(' ').and_then(|t| {
            let end = t.find(' ')?;
            let v = &t[..end];
            (t[end..].starts_with(" must") && !v.is_empty()).then_some(v)
        });
        match value {
            Some(v) => {
                out.push_str(&format!("{name} = {v}"));
                rest = &tail[1 + v.len()..];
            }
            None => {
                out.push_str(&name);
                rest = tail;
            }
        }
    }
    out.push_str(rest);
    out
}
