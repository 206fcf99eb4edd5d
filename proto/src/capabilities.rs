//! Capabilities: what a worker evaluates with, and what a run requires of the workers that
//! evaluate it, as `key=value` strings: `simulator=rapier` (trot's own worker),
//! `simulator=pybullet` (the paper's simulator, a Python evaluator), `robot=physical:NAME` (an
//! evaluator driving a real robot). A worker offers a set in its Hello; a run states the set it
//! requires (RunSpec.requires, `simulator=rapier` unless it says otherwise), and a worker
//! serves the run only if it offers every requirement.
//!
//! Defined here, in the wire's crate, so that the coordinator (which checks a Hello's and a
//! spec's), trot's worker (which offers [`RAPIER`]) and the command line read them alike. A
//! run that requires [`RAPIER`] is inside the bit-identical contract (its workers are of one
//! build, [`Capabilities::bit_identical`]); any other run is not (docs/reliability.md).
//!
//! The grammar: a key of lowercase ASCII letters, digits, `_`, `-` and `.`, starting with a
//! letter; `=`; a value of printable ASCII without spaces or `=`; at most
//! [`MAX_CAPABILITY_BYTES`] in all, and at most [`MAX_CAPABILITIES`] of them. Matching is by
//! equal strings: `simulator=rapier` and `simulator=Rapier` are different capabilities. A set
//! holds each once, sorted, however often and in whatever order it was given.

use crate::limits::{MAX_CAPABILITIES, MAX_CAPABILITY_BYTES};
use std::collections::BTreeSet;
use std::fmt;

/// What trot's own worker offers, and what a run requires unless it states otherwise.
pub const RAPIER: &str = "simulator=rapier";

/// How a capability naming a real robot begins: `robot=physical:NAME` is offered by an
/// evaluator driving the robot NAME, and a run requiring one is a physical run, whose every
/// task is a trial on the robot (docs/physical.md).
pub const PHYSICAL_PREFIX: &str = "robot=physical:";

/// A set of capabilities (or of requirements), each once, in order.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct Capabilities(BTreeSet<String>);

/// Capabilities that are not well formed, the bad one named.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CapabilityError {
    #[error(
        "{0:?} is not a capability: one is key=value, a key of lowercase letters, digits, '_', \
         '-' or '.' that starts with a letter and a value of printable ASCII without spaces or \
         '=' (e.g. {RAPIER})"
    )]
    Malformed(String),
    #[error("{text:?} is {bytes} bytes long: at most {MAX_CAPABILITY_BYTES}")]
    TooLong { text: String, bytes: usize },
    #[error("{0} given: at most {MAX_CAPABILITIES}")]
    TooMany(usize),
}

impl Capabilities {
    /// The set `given` names, each checked (the first bad one is the error).
    pub fn parse<S: AsRef<str>>(given: &[S]) -> Result<Capabilities, CapabilityError> {
        if given.len() > MAX_CAPABILITIES {
            return Err(CapabilityError::TooMany(given.len()));
        }
        given.iter().map(|one| check(one.as_ref())).collect()
    }

    /// The set of trot's own worker: [`RAPIER`].
    pub fn rapier() -> Capabilities {
        Capabilities::from_iter([RAPIER])
    }

    /// Whether every capability of `required` is in this set.
    pub fn includes(&self, required: &Capabilities) -> bool {
        required.0.is_subset(&self.0)
    }

    pub fn contains(&self, capability: &str) -> bool {
        self.0.contains(capability)
    }

    /// Whether a run requiring this set is inside the bit-identical contract: it requires
    /// [`RAPIER`], whose episodes one build reproduces bit for bit.
    pub fn bit_identical(&self) -> bool {
        self.contains(RAPIER)
    }

    /// Whether a run requiring this set drives a real robot: it requires a
    /// `robot=physical:NAME` capability ([`PHYSICAL_PREFIX`]).
    pub fn physical(&self) -> bool {
        self.iter().any(|c| c.starts_with(PHYSICAL_PREFIX))
    }

    pub fn iter(&self) -> impl Iterator<Item = &str> {
        self.0.iter().map(String::as_str)
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The set as the wire carries it.
    pub fn to_vec(&self) -> Vec<String> {
        self.0.iter().cloned().collect()
    }
}

/// A set of capabilities already checked (or read back from a checked spec): not checked again.
impl<S: Into<String>> FromIterator<S> for Capabilities {
    fn from_iter<I: IntoIterator<Item = S>>(items: I) -> Capabilities {
        Capabilities(items.into_iter().map(Into::into).collect())
    }
}

/// The set as `key=value` items separated by ", ".
impl fmt::Display for Capabilities {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let items: Vec<&str> = self.iter().collect();
        f.write_str(&items.join(", "))
    }
}

/// `text` if it is a well-formed capability.
fn check(text: &str) -> Result<String, CapabilityError> {
    if text.len() > MAX_CAPABILITY_BYTES {
        return Err(CapabilityError::TooLong {
            text: text.chars().take(MAX_CAPABILITY_BYTES).collect(),
            bytes: text.len(),
        });
    }
    let malformed = || CapabilityError::Malformed(text.to_string());
    let (key, value) = text.split_once('=').ok_or_else(malformed)?;
    let key_ok = key.starts_with(|c: char| c.is_ascii_lowercase())
        && key
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "_-.".contains(c));
    let value_ok = !value.is_empty() && value.chars().all(|c| c.is_ascii_graphic() && c != '=');
    if key_ok && value_ok {
        Ok(text.to_string())
    } else {
        Err(malformed())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn well_formed_capabilities_parse_into_one_sorted_set() {
        let set = Capabilities::parse(&[
            "simulator=pybullet",
            "robot=physical:rig-1",
            "simulator=pybullet",
        ])
        .unwrap();
        assert_eq!(set.to_vec(), ["robot=physical:rig-1", "simulator=pybullet"]);
        assert!(set.physical() && !Capabilities::rapier().physical());
        assert_eq!(set.to_string(), "robot=physical:rig-1, simulator=pybullet");
        assert!(!set.bit_identical());
        assert!(Capabilities::rapier().bit_identical());
    }

    #[test]
    fn a_set_includes_another_only_if_it_holds_every_one_of_it() {
        let offered = Capabilities::from_iter(["simulator=rapier", "gpu=none"]);
        assert!(offered.includes(&Capabilities::rapier()));
        assert!(offered.includes(&Capabilities::default()));
        assert!(!offered.includes(&Capabilities::from_iter(["simulator=pybullet"])));
        assert!(!Capabilities::rapier().includes(&offered));
    }

    #[test]
    fn a_malformed_capability_is_refused_by_name() {
        for bad in [
            "simulator",
            "=rapier",
            "simulator=",
            "Simulator=rapier",
            "sim ulator=x",
            "a=b c",
            "a=b=c",
            "1a=b",
            "a=é",
        ] {
            assert_eq!(
                Capabilities::parse(&[RAPIER, bad]),
                Err(CapabilityError::Malformed(bad.into())),
                "{bad}"
            );
        }
        let message = Capabilities::parse(&["simulator"]).unwrap_err().to_string();
        assert!(
            message.starts_with("\"simulator\" is not a capability: one is key=value"),
            "{message}"
        );
    }

    #[test]
    fn too_long_a_capability_and_too_many_are_refused_with_the_limit() {
        let long = format!("robot=physical:{}", "x".repeat(MAX_CAPABILITY_BYTES));
        let message = Capabilities::parse(&[long]).unwrap_err().to_string();
        assert!(message.ends_with("bytes long: at most 128"), "{message}");
        let many: Vec<String> = (0..=MAX_CAPABILITIES).map(|i| format!("k{i}=v")).collect();
        assert_eq!(
            Capabilities::parse(&many),
            Err(CapabilityError::TooMany(MAX_CAPABILITIES + 1))
        );
        assert_eq!(
            Capabilities::parse(&many[..MAX_CAPABILITIES])
                .unwrap()
                .iter()
                .count(),
            MAX_CAPABILITIES
        );
    }
}
