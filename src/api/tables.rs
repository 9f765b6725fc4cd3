//! Reading the name-keyed JSON tables (`channel.r1.s1.L.r2`) into index-ordered vectors.

use indexmap::IndexMap;

use crate::model::{Distribution, Names, ValidationError, cost};

/// `{name: number}`.
pub type Table1 = IndexMap<String, f64>;
/// `{name: {name: number}}`.
pub type Table2 = IndexMap<String, Table1>;
/// Three levels of names, e.g. `comm_cost[rate][state][power]`.
pub type Table3 = IndexMap<String, Table2>;
/// Four levels of names, e.g. `channel[from][state][power][to]`.
pub type Table4 = IndexMap<String, Table3>;

/// The entries of `map` in the order of `names`, `None` where a name is absent. A key that is not
/// one of `names` is an error at `field.key`.
pub fn by_name<'a, V>(
    field: &str,
    map: &'a IndexMap<String, V>,
    names: &Names,
    what: &str,
) -> Result<Vec<Option<&'a V>>, ValidationError> {
    let mut out = vec![None; names.len()];
    for (key, value) in map {
        let index = names
            .index_of(key)
            .ok_or_else(|| unknown(field, key, names, what))?;
        out[index] = Some(value);
    }
    Ok(out)
}

/// The error for a key of the table at `field` that is not one of `names`.
fn unknown(field: &str, key: &str, names: &Names, what: &str) -> ValidationError {
    ValidationError::new(
        format!("{field}.{key}"),
        format!(
            "unknown {what} {key:?}; the {what}s are {}",
            names.as_slice().join(", ")
        ),
    )
}

/// A distribution over `names` given as `{name: probability}`; absent names have probability 0,
/// an absent table is an error.
pub fn distribution(
    field: &str,
    map: Option<&IndexMap<String, f64>>,
    names: &Names,
    what: &str,
) -> Result<Distribution, ValidationError> {
    let map = map.ok_or_else(|| {
        ValidationError::new(
            field,
            format!("missing: give a distribution over the {what}s"),
        )
    })?;
    // By entry, not by name: a row names a few of a floor's thousands of cells.
    let mut entries = Vec::with_capacity(map.len());
    for (key, p) in map {
        let index = names
            .index_of(key)
            .ok_or_else(|| unknown(field, key, names, what))?;
        entries.push((index, *p));
    }
    entries.sort_unstable_by_key(|e| e.0);
    Distribution::from_entries(field, names.len(), entries)
}

/// Costs over `names`, 0 where absent.
pub fn numbers(
    field: &str,
    map: Option<&IndexMap<String, f64>>,
    names: &Names,
    what: &str,
) -> Result<Vec<f64>, ValidationError> {
    let Some(map) = map else {
        return Ok(vec![0.0; names.len()]);
    };
    by_name(field, map, names, what)?
        .into_iter()
        .zip(names.as_slice())
        .map(|(v, name)| cost(&format!("{field}.{name}"), v.copied().unwrap_or(0.0)))
        .collect()
}

/// A name-keyed table of `values` in the order of `names`.
pub fn named<T: Clone>(names: &Names, values: impl IntoIterator<Item = T>) -> IndexMap<String, T> {
    names.as_slice().iter().cloned().zip(values).collect()
}

/// `values`, laid out row-major over `(a, b)`, as `{a: {b: v}}`.
pub fn table2(a: &Names, b: &Names, values: &[f64]) -> Table2 {
    let w = b.len();
    named(
        a,
        (0..a.len()).map(|k| named(b, values[k * w..(k + 1) * w].to_vec())),
    )
}

/// `values`, laid out row-major over `(a, b, c)`, as `{a: {b: {c: v}}}`.
pub fn table3(a: &Names, b: &Names, c: &Names, values: &[f64]) -> Table3 {
    let w = b.len() * c.len();
    named(
        a,
        (0..a.len()).map(|k| table2(b, c, &values[k * w..(k + 1) * w])),
    )
}

/// `values`, laid out row-major over `(a, b, c, d)`, as `{a: {b: {c: {d: v}}}}`.
pub fn table4(a: &Names, b: &Names, c: &Names, d: &Names, values: &[f64]) -> Table4 {
    let w = b.len() * c.len() * d.len();
    named(
        a,
        (0..a.len()).map(|k| table3(b, c, d, &values[k * w..(k + 1) * w])),
    )
}
