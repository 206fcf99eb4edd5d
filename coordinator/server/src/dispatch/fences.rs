//! Fences: workers kept from every task after their answer to a verified task disagreed with
//! the answers that agreed ([`crate::dispatch::verification`]).
//!
//! A fence holds a worker's identity, [`FenceKey`] (its name and its determinism
//! fingerprint), not one connection, so a fenced worker that reconnects is still fenced. Fences live in the
//! coordinator's memory: they end when it restarts, or when an operator clears them
//! (`ClearFences`, `trot workers unfence`). Clearing goes by name, lifting the fences of every
//! fingerprint of that name.

use std::collections::BTreeMap;

/// Who a fence stops, and who counts as a different worker for verification: a worker's name
/// and the determinism fingerprint it announced (its build, as far as its bits go).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct FenceKey {
    pub name: String,
    pub fingerprint: String,
}

impl FenceKey {
    /// The key of a worker whose Hello gave `name` and `fingerprint`: the one place a
    /// session's identity is made.
    pub fn of(name: &str, fingerprint: &str) -> FenceKey {
        FenceKey {
            name: name.to_string(),
            fingerprint: fingerprint.to_string(),
        }
    }
}

impl std::fmt::Display for FenceKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} (fingerprint {})", self.name, self.fingerprint)
    }
}

/// Which fences an operator clears.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Unfence {
    /// Those on this worker name, of every fingerprint.
    Named(String),
    All,
}

/// A request to clear fences that names nothing, or too much, or a worker that is not fenced.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum UnfenceError {
    #[error("name: empty; give the name of a fenced worker, or all")]
    NoName,
    #[error("name = '{0}' and all: give one or the other")]
    NameAndAll(String),
    #[error("no fenced worker is named '{0}'")]
    NotFenced(String),
}

impl Unfence {
    /// What a request's `name` and `all` ask to clear.
    pub fn of(name: &str, all: bool) -> Result<Unfence, UnfenceError> {
        match (name.is_empty(), all) {
            (true, false) => Err(UnfenceError::NoName),
            (false, true) => Err(UnfenceError::NameAndAll(name.to_string())),
            (true, true) => Ok(Unfence::All),
            (false, false) => Ok(Unfence::Named(name.to_string())),
        }
    }
}

/// A fence that was cleared: whom it held and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Cleared {
    pub key: FenceKey,
    pub reason: String,
}

/// The fences raised since the coordinator started, each with its reason.
#[derive(Debug, Default)]
pub struct Fences {
    fences: BTreeMap<FenceKey, String>,
}

impl Fences {
    /// Fences `key` off for `reason`; false if it already was (the first reason stays).
    pub fn raise(&mut self, key: &FenceKey, reason: String) -> bool {
        if self.fences.contains_key(key) {
            return false;
        }
        self.fences.insert(key.clone(), reason);
        true
    }

    /// Why `key` is fenced, if it is.
    pub fn reason(&self, key: &FenceKey) -> Option<&str> {
        self.fences.get(key).map(String::as_str)
    }

    /// Clears the fences `which` names; a name that holds none is refused.
    pub fn clear(&mut self, which: &Unfence) -> Result<Vec<Cleared>, UnfenceError> {
        let keys: Vec<FenceKey> = self
            .fences
            .keys()
            .filter(|key| match which {
                Unfence::All => true,
                Unfence::Named(name) => key.name == *name,
            })
            .cloned()
            .collect();
        if let (Unfence::Named(name), true) = (which, keys.is_empty()) {
            return Err(UnfenceError::NotFenced(name.clone()));
        }
        Ok(keys
            .into_iter()
            .map(|key| {
                let reason = self.fences.remove(&key).expect("a fence");
                Cleared { key, reason }
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fence_holds_a_name_and_fingerprint_until_cleared_by_name_or_all() {
        let mut fences = Fences::default();
        let liar = FenceKey::of("liar", "raw");
        assert!(fences.raise(&liar, "first".into()));
        assert!(!fences.raise(&liar, "second".into()), "raised twice");
        assert!(fences.raise(&FenceKey::of("liar", "other"), "other".into()));
        assert!(fences.raise(&FenceKey::of("cheat", "raw"), "cheat".into()));
        assert_eq!(fences.reason(&liar), Some("first"));
        assert_eq!(fences.reason(&FenceKey::of("honest", "raw")), None);

        let cleared = fences.clear(&Unfence::Named("liar".into())).unwrap();
        let fingerprints: Vec<&str> = cleared.iter().map(|c| c.key.fingerprint.as_str()).collect();
        assert_eq!(fingerprints, ["other", "raw"]);
        assert_eq!(fences.reason(&liar), None);
        assert_eq!(
            fences.clear(&Unfence::Named("liar".into())),
            Err(UnfenceError::NotFenced("liar".into()))
        );
        assert_eq!(fences.clear(&Unfence::All).unwrap().len(), 1);
        assert_eq!(fences.clear(&Unfence::All), Ok(vec![]));
    }

    #[test]
    fn a_request_must_name_a_worker_or_all_but_not_both() {
        assert_eq!(Unfence::of("", false), Err(UnfenceError::NoName));
        assert_eq!(
            Unfence::of("w", true).unwrap_err().to_string(),
            "name = 'w' and all: give one or the other"
        );
        assert_eq!(Unfence::of("", true), Ok(Unfence::All));
        assert_eq!(Unfence::of("w", false), Ok(Unfence::Named("w".into())));
    }
}
