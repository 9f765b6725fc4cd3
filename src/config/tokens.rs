//! The API tokens the service accepts: named, and kept only as hashes.

use sha2::{Digest, Sha256};
use subtle::ConstantTimeEq;

/// The named tokens a client may present, as hashes.
#[derive(Clone, Default, PartialEq, Eq)]
pub struct Tokens {
    entries: Vec<(String, [u8; 32])>,
}

impl std::fmt::Debug for Tokens {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<&str> = self.entries.iter().map(|(n, _)| n.as_str()).collect();
        f.debug_struct("Tokens").field("names", &names).finish()
    }
}

fn hash(token: &str) -> [u8; 32] {
    Sha256::digest(token.as_bytes()).into()
}

impl Tokens {
    /// Parses `name:token` entries, one a line or separated by commas; blank lines and lines
    /// starting with `#` are skipped. `source` names where they came from in errors.
    pub fn parse(text: &str, source: &str) -> Result<Self, String> {
        let mut entries = Vec::new();
        for (i, entry) in text
            .split(['\n', ','])
            .map(str::trim)
            .enumerate()
            .filter(|(_, e)| !e.is_empty() && !e.starts_with('#'))
        {
            let (name, token) = entry
                .split_once(':')
                .filter(|(n, t)| !n.trim().is_empty() && !t.trim().is_empty())
                .ok_or_else(|| format!("{source}: entry {} is not name:token", i + 1))?;
            let (name, token) = (name.trim(), token.trim());
            if entries.iter().any(|(n, _): &(String, _)| n == name) {
                return Err(format!("{source}: the name {name:?} is given twice"));
            }
            entries.push((name.to_string(), hash(token)));
        }
        if entries.is_empty() {
            return Err(format!("{source}: no name:token entry"));
        }
        Ok(Self { entries })
    }

    /// Whether any token is configured (access is then restricted).
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The name of the token `presented`, comparing its hash with every entry in constant time.
    pub fn identify(&self, presented: &str) -> Option<&str> {
        let digest = hash(presented);
        let mut found = None;
        for (name, stored) in &self.entries {
            if bool::from(stored.ct_eq(&digest)) {
                found = Some(name.as_str());
            }
        }
        found
    }
}
