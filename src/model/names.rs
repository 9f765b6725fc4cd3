use std::collections::HashMap;

use super::error::ValidationError;

/// Longest name accepted for a rate, power, state or action.
const MAX_NAME_LEN: usize = 64;

/// An ordered list of distinct, non-empty names (of rates, powers, states or actions), resolving a
/// name to its index.
#[derive(Debug, Clone, PartialEq)]
pub struct Names {
    names: Vec<String>,
    index: HashMap<String, usize>,
}

impl Names {
    /// Checks the names found at `field` (`field[i]` names entry `i` in errors).
    pub fn parse(field: &str, names: Vec<String>) -> Result<Self, ValidationError> {
        if names.is_empty() {
            return Err(ValidationError::new(field, "must list at least one name"));
        }
        let mut index = HashMap::with_capacity(names.len());
        for (i, name) in names.iter().enumerate() {
            if name.is_empty() || name.len() > MAX_NAME_LEN {
                return Err(ValidationError::new(
                    format!("{field}[{i}]"),
                    format!("a name must have 1 to {MAX_NAME_LEN} bytes, got {name:?}"),
                ));
            }
            if index.insert(name.clone(), i).is_some() {
                return Err(ValidationError::new(
                    format!("{field}[{i}]"),
                    format!("duplicate name {name:?}"),
                ));
            }
        }
        Ok(Self { names, index })
    }

    /// Index of `name`, if listed.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.index.get(name).copied()
    }

    /// Name of entry `index`.
    pub fn name(&self, index: usize) -> &str {
        &self.names[index]
    }

    /// All names in order.
    pub fn as_slice(&self) -> &[String] {
        &self.names
    }

    /// Number of names.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Always false for parsed names.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_duplicates_with_their_index() {
        let err = Names::parse("powers", vec!["L".into(), "H".into(), "L".into()]).unwrap_err();
        assert_eq!(err.field, "powers[2]");
        assert_eq!(err.message, "duplicate name \"L\"");
    }

    #[test]
    fn resolves_names_to_indices() {
        let names = Names::parse("s", vec!["a".into(), "b".into()]).unwrap();
        assert_eq!(names.index_of("b"), Some(1));
        assert_eq!(names.index_of("c"), None);
        assert_eq!(names.name(0), "a");
    }
}
