//! The `--max-runs` cap as an atomic reservation.
//!
//! Creating a run takes time between the capacity check and the moment the run is listed (its
//! bundle is unpacked and built, the run recorded in the store), so a check that only counted
//! the listed runs would let concurrent creates all pass it. Instead a create first
//! [reserves](RunCapacity::reserve) places for its runs, counting the unfinished runs and every
//! place already reserved under one lock; it then does its slow steps and finally
//! [admits](Reservation::admit) its runs in place of the places, under the same lock. A create
//! that fails on the way gives its places back when its reservation is dropped.

use crate::runs::handle::{RunHandle, Runs};
use std::sync::{Arc, Mutex, MutexGuard};
use trot_proto::states::is_finished;

/// The new runs would take the unfinished runs (those being created included) past
/// `--max-runs`.
#[derive(Debug, thiserror::Error)]
#[error(
    "{unfinished} runs are unfinished and {more} more were asked for; this coordinator takes at \
     most {max} at once (--max-runs {max}): wait for some to end or cancel them"
)]
pub struct AtCapacity {
    pub unfinished: usize,
    pub more: usize,
    pub max: usize,
}

/// Most runs that may be unfinished at once, and the places reserved for runs being created.
pub struct RunCapacity {
    max: usize,
    reserved: Mutex<usize>,
}

/// Places reserved for runs being created: given back when dropped, unless admitted.
#[must_use = "a reservation is given back when dropped"]
pub struct Reservation<'a> {
    capacity: &'a RunCapacity,
    places: usize,
}

impl RunCapacity {
    pub fn new(max: usize) -> RunCapacity {
        RunCapacity {
            max,
            reserved: Mutex::new(0),
        }
    }

    fn reserved(&self) -> MutexGuard<'_, usize> {
        self.reserved.lock().expect("run capacity")
    }

    /// Reserves `more` places, or refuses if they would take the unfinished runs of `runs`
    /// and the places already reserved past the cap.
    pub fn reserve(&self, runs: &Runs, more: usize) -> Result<Reservation<'_>, AtCapacity> {
        let mut reserved = self.reserved();
        let listed = runs.list().iter().filter(|r| !r.peek(is_finished)).count();
        let unfinished = listed + *reserved;
        if unfinished + more > self.max {
            return Err(AtCapacity {
                unfinished,
                more,
                max: self.max,
            });
        }
        *reserved += more;
        Ok(Reservation {
            capacity: self,
            places: more,
        })
    }
}

impl Reservation<'_> {
    /// Lists `new` in `runs` in place of the reserved places, in one step as
    /// [`RunCapacity::reserve`] sees it.
    pub fn admit(mut self, runs: &Runs, new: &[Arc<RunHandle>]) {
        debug_assert_eq!(new.len(), self.places, "runs admitted for their places");
        let mut reserved = self.capacity.reserved();
        for run in new {
            runs.insert(&run.id, run.clone());
        }
        *reserved -= self.places;
        self.places = 0;
    }
}

impl Drop for Reservation<'_> {
    fn drop(&mut self) {
        if self.places > 0 {
            *self.capacity.reserved() -= self.places;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use trot_proto::{Run, RunState};

    fn run(id: &str, state: RunState) -> Arc<RunHandle> {
        RunHandle::new(Run {
            id: id.into(),
            state: state as i32,
            ..Default::default()
        })
    }

    #[test]
    fn reserved_places_count_until_admitted_or_given_back() {
        let capacity = RunCapacity::new(3);
        let runs = Runs::default();
        runs.insert("done", run("done", RunState::Succeeded));
        let first = capacity.reserve(&runs, 2).expect("2 of 3 places");
        let refused = capacity.reserve(&runs, 2).err().expect("2 more would be 4");
        assert_eq!((refused.unfinished, refused.more), (2, 2));
        let new = [run("a", RunState::Queued), run("b", RunState::Queued)];
        first.admit(&runs, &new);
        assert!(capacity.reserve(&runs, 2).is_err(), "2 listed, 2 more");
        let last = capacity.reserve(&runs, 1).expect("the third place");
        drop(last);
        let again = capacity
            .reserve(&runs, 1)
            .expect("a place given back is free again");
        assert_eq!(capacity.reserve(&runs, 1).err().unwrap().unfinished, 3);
        drop(again);
    }
}
