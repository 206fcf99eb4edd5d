//! Kinds of workers, and what a run needs of its workers: the scheduler's matching.
//!
//! A worker's [`Kind`] is its determinism fingerprint and the capabilities its Hello offers
//! (`trot_proto::capabilities`); a run's [`Needs`] is the capabilities it requires and, for a
//! run inside the bit-identical contract, the one fingerprint its workers must have
//! ([`Kind::serves`], the one place where workers are matched to runs). A fleet holds few
//! kinds (one per build and evaluator) and many workers, so the scheduler indexes its ready
//! workers by kind ([`Kinds`]): a run's tasks visit the kinds that serve it, never every
//! worker.

use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;
use trot_proto::capabilities::Capabilities;

/// What a worker is: its build and what it evaluates with.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Kind {
    pub fingerprint: String,
    pub capabilities: Capabilities,
}

/// What a run needs of the workers that evaluate its tasks.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Needs {
    /// Capabilities every one of its workers must offer.
    pub requires: Capabilities,
    /// The fingerprint its workers must have: the coordinator's own or the run's pin for a run
    /// inside the bit-identical contract; None (any build) for another, unless pinned.
    pub fingerprint: Option<String>,
}

impl Kind {
    /// Whether workers of this kind may evaluate the tasks of a run that needs `needs`: they
    /// offer every requirement and, if the run names a fingerprint, have it.
    pub fn serves(&self, needs: &Needs) -> bool {
        self.capabilities.includes(&needs.requires)
            && needs
                .fingerprint
                .as_ref()
                .is_none_or(|f| *f == self.fingerprint)
    }
}

/// The kinds of the connected workers, each with its ready workers.
#[derive(Default)]
pub struct Kinds {
    fleets: HashMap<Kind, Fleet>,
}

struct Fleet {
    /// The kind, shared by its sessions.
    kind: Arc<Kind>,
    /// Connected sessions of this kind.
    sessions: usize,
    /// Its workers that may be given a task now, by when they became ready (a place in line,
    /// to worker key), longest waiting first.
    ready: BTreeMap<u64, u64>,
}

impl Kinds {
    /// A session of `kind` joined; returns the kind, shared by every session of it.
    pub fn enter(&mut self, kind: Kind) -> Arc<Kind> {
        let fleet = self.fleets.entry(kind).or_insert_with_key(|kind| Fleet {
            kind: Arc::new(kind.clone()),
            sessions: 0,
            ready: BTreeMap::new(),
        });
        fleet.sessions += 1;
        fleet.kind.clone()
    }

    /// A session of `kind` left (out of line already): the kind goes with its last session.
    pub fn leave(&mut self, kind: &Kind) {
        if let Some(fleet) = self.fleets.get_mut(kind) {
            fleet.sessions -= 1;
            if fleet.sessions == 0 {
                self.fleets.remove(kind);
            }
        }
    }

    /// Worker `key` of `kind` is ready, in line at `at`.
    pub fn line_up(&mut self, kind: &Kind, at: u64, key: u64) {
        if let Some(fleet) = self.fleets.get_mut(kind) {
            fleet.ready.insert(at, key);
        }
    }

    /// The worker in line at `at` of `kind` is no longer ready.
    pub fn step_out(&mut self, kind: &Kind, at: u64) {
        if let Some(fleet) = self.fleets.get_mut(kind) {
            fleet.ready.remove(&at);
        }
    }

    /// The first ready worker of `kind` in line at `from` or later: its place and key.
    pub fn next_ready(&self, kind: &Kind, from: u64) -> Option<(u64, u64)> {
        let fleet = self.fleets.get(kind)?;
        fleet
            .ready
            .range(from..)
            .next()
            .map(|(&at, &key)| (at, key))
    }

    /// The kinds that serve some of `needs`, in order.
    pub fn serving(&self, needs: &[Arc<Needs>]) -> Vec<Arc<Kind>> {
        let mut kinds: Vec<Arc<Kind>> = self
            .fleets
            .values()
            .filter(|fleet| needs.iter().any(|one| fleet.kind.serves(one)))
            .map(|fleet| fleet.kind.clone())
            .collect();
        kinds.sort();
        kinds
    }

    /// Forgets every kind (the coordinator is stopping).
    pub fn clear(&mut self) {
        self.fleets.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kind(fingerprint: &str, capabilities: &[&str]) -> Kind {
        Kind {
            fingerprint: fingerprint.into(),
            capabilities: Capabilities::from_iter(capabilities.iter().copied()),
        }
    }

    fn needs(requires: &[&str], fingerprint: Option<&str>) -> Needs {
        Needs {
            requires: Capabilities::from_iter(requires.iter().copied()),
            fingerprint: fingerprint.map(Into::into),
        }
    }

    #[test]
    fn a_kind_serves_needs_whose_every_requirement_it_offers_and_whose_fingerprint_it_has() {
        let rapier = kind("aa", &["simulator=rapier"]);
        let pybullet = kind("bb", &["simulator=pybullet", "gpu=none"]);
        let inside = needs(&["simulator=rapier"], Some("aa"));
        assert!(rapier.serves(&inside));
        assert!(!kind("cc", &["simulator=rapier"]).serves(&inside));
        assert!(!pybullet.serves(&inside));
        let outside = needs(&["simulator=pybullet"], None);
        assert!(pybullet.serves(&outside));
        assert!(!rapier.serves(&outside));
        assert!(!pybullet.serves(&needs(&["simulator=pybullet"], Some("aa"))));
    }

    #[test]
    fn sessions_of_one_kind_share_it_and_it_goes_with_the_last() {
        let mut kinds = Kinds::default();
        let rapier = kind("aa", &["simulator=rapier"]);
        let first = kinds.enter(rapier.clone());
        let second = kinds.enter(rapier.clone());
        assert!(Arc::ptr_eq(&first, &second));
        kinds.line_up(&rapier, 7, 1);
        kinds.line_up(&rapier, 9, 2);
        assert_eq!(kinds.next_ready(&rapier, 0), Some((7, 1)));
        assert_eq!(kinds.next_ready(&rapier, 8), Some((9, 2)));
        kinds.step_out(&rapier, 9);
        assert_eq!(kinds.next_ready(&rapier, 8), None);
        let wanted = [Arc::new(needs(&["simulator=rapier"], None))];
        assert_eq!(kinds.serving(&wanted).len(), 1);
        kinds.leave(&rapier);
        assert_eq!(kinds.serving(&wanted).len(), 1);
        kinds.leave(&rapier);
        assert!(kinds.serving(&wanted).is_empty());
    }
}
