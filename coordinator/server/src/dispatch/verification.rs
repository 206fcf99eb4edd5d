//! Verified evaluation, for fleets that are not trusted: a candidate of a run with
//! `replicas` N > 1 counts only once N different workers have returned the same answer.
//!
//! Episodes are bit-exact (docs/physics.md), so honest workers of one build return the same
//! bits for a task; a worker that returns other bits is wrong. Each task keeps a [`Ballot`] of
//! the answers it got, one per worker identity ([`FenceKey`]: name and fingerprint, so a worker that
//! reconnects cannot answer twice). Two answers agree when they are the same error, or
//! outcomes equal bit for bit in every field but the wall time. While no N answers agree the
//! task wants more, from workers that have not answered it; once N agree, their answer is the
//! task's and the workers that answered otherwise are to be fenced ([`crate::dispatch::fences`]). A task
//! whose `2N + 1` answers hold no N that agree is hung: its run cannot trust any of them. With
//! N = 1 (unverified runs) the first answer is the task's, as before verification existed.
//!
//! What it cannot catch: N workers that return the same wrong answer (collusion, or one
//! worker under several names).

use crate::dispatch::fences::FenceKey;
use std::time::Instant;
use trot_proto as proto;

/// A worker's answer to a task: an outcome, or the candidate's error (a diverged episode).
pub type Answer = Result<proto::Outcome, String>;

/// One worker's answer to a task.
#[derive(Debug, Clone)]
pub struct Vote {
    /// The session that answered.
    pub worker: u64,
    pub who: FenceKey,
    pub answer: Answer,
    /// When the task was issued to it.
    pub dispatched: Instant,
}

/// The answers a task got, until enough agree.
#[derive(Debug)]
pub struct Ballot {
    replicas: usize,
    votes: Vec<Vote>,
}

/// What a ballot says after an answer.
#[derive(Debug)]
pub enum Tally {
    /// Not enough answers agree yet: the task wants more.
    Open,
    /// Enough agree: the task has its answer.
    Agreed(Verdict),
    /// Too many answers and not enough agree: the task cannot be trusted; why.
    Hung(String),
}

/// A settled ballot: the first of the agreeing answers, the others that agreed with it, and
/// the answers that did not.
#[derive(Debug)]
pub struct Verdict {
    pub accepted: Vote,
    pub confirmed: Vec<Vote>,
    pub dissent: Vec<Vote>,
}

impl Ballot {
    /// A ballot wanting `replicas` agreeing answers (0 counts as 1).
    pub fn new(replicas: u32) -> Ballot {
        Ballot {
            replicas: replicas.max(1) as usize,
            votes: Vec::new(),
        }
    }

    /// How many different workers must agree.
    pub fn replicas(&self) -> usize {
        self.replicas
    }

    /// Whether `who` has answered (any session of that worker).
    pub fn answered_by(&self, who: &FenceKey) -> bool {
        self.votes.iter().any(|v| v.who == *who)
    }

    /// How many more answers the task needs at least: those still missing from its largest
    /// set of agreeing answers.
    pub fn wanted(&self) -> usize {
        self.replicas - self.largest_agreement().len().min(self.replicas)
    }

    /// Counts `vote`, whose worker must not have answered before.
    pub fn cast(&mut self, vote: Vote) -> Tally {
        debug_assert!(
            !self.answered_by(&vote.who),
            "a second answer from one worker"
        );
        self.votes.push(vote);
        let agreeing = self.largest_agreement();
        if agreeing.len() >= self.replicas {
            let (mut agreed, mut dissent) = (Vec::new(), Vec::new());
            for (i, vote) in std::mem::take(&mut self.votes).into_iter().enumerate() {
                if agreeing.contains(&i) {
                    agreed.push(vote);
                } else {
                    dissent.push(vote);
                }
            }
            let confirmed = agreed.split_off(1);
            let accepted = agreed.pop().expect("an agreeing answer");
            return Tally::Agreed(Verdict {
                accepted,
                confirmed,
                dissent,
            });
        }
        if self.votes.len() > 2 * self.replicas {
            let names: Vec<&str> = self.votes.iter().map(|v| v.who.name.as_str()).collect();
            return Tally::Hung(format!(
                "got {} answers (from {}) and no {} of them agree",
                self.votes.len(),
                names.join(", "),
                self.replicas
            ));
        }
        Tally::Open
    }

    /// Forgets the answers of `who` (it was fenced off): the task wants others instead.
    pub fn strike(&mut self, who: &FenceKey) {
        self.votes.retain(|v| v.who != *who);
    }

    /// The indices of the largest set of agreeing answers (the earliest such set on a tie).
    fn largest_agreement(&self) -> Vec<usize> {
        let mut largest = Vec::new();
        for vote in &self.votes {
            let set: Vec<usize> = (0..self.votes.len())
                .filter(|&i| agree(&self.votes[i].answer, &vote.answer))
                .collect();
            if set.len() > largest.len() {
                largest = set;
            }
        }
        largest
    }
}

/// Whether two answers are the same: the same error, or outcomes equal bit for bit in every
/// field but the wall time (which differs from machine to machine and run to run).
pub fn agree(a: &Answer, b: &Answer) -> bool {
    difference(a, b).is_none()
}

/// Why `dissent`'s worker is fenced: it disagreed with the verdict's agreeing workers, on this
/// task, in this way.
pub fn dissent_reason(task: &proto::Task, verdict: &Verdict, dissent: &Vote) -> String {
    let agreeing: Vec<&str> = std::iter::once(&verdict.accepted)
        .chain(&verdict.confirmed)
        .map(|v| v.who.name.as_str())
        .collect();
    let how = difference(&dissent.answer, &verdict.accepted.answer).unwrap_or_default();
    format!(
        "disagreed with {} on candidate {} of round {} of run {}: {how}",
        agreeing.join(" and "),
        task.candidate,
        task.round,
        task.run_id
    )
}

/// How `a` differs from `b` (the first field that does), or None if they agree.
fn difference(a: &Answer, b: &Answer) -> Option<String> {
    match (a, b) {
        (Ok(a), Ok(b)) => fields(a)
            .into_iter()
            .zip(fields(b))
            .find(|((_, x), (_, y))| x.bits() != y.bits())
            .map(|((field, x), (_, y))| format!("{field} = {x} where they found {y}")),
        (Err(a), Err(b)) if a == b => None,
        (Err(a), Err(b)) => Some(format!("the error '{a}' where they found '{b}'")),
        (Ok(a), Err(b)) => Some(format!(
            "an outcome (fitness = {}) where they found the error '{b}'",
            a.fitness
        )),
        (Err(a), Ok(b)) => Some(format!(
            "the error '{a}' where they found fitness = {}",
            b.fitness
        )),
    }
}

/// One compared field of an outcome.
#[derive(Clone, Copy)]
enum Field {
    Real(f64),
    Flag(bool),
    Count(u64),
}

impl Field {
    fn bits(self) -> u64 {
        match self {
            Field::Real(x) => x.to_bits(),
            Field::Flag(x) => u64::from(x),
            Field::Count(x) => x,
        }
    }
}

impl std::fmt::Display for Field {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Field::Real(x) => write!(f, "{x:?}"),
            Field::Flag(x) => write!(f, "{x}"),
            Field::Count(x) => write!(f, "{x}"),
        }
    }
}

/// Every field of `outcome` that answers must agree on: all but the wall time. The pattern
/// names every field, so a field added to Outcome fails to compile here until it is placed.
/// An invalid trial's reason is free text: answers agree on whether there is one.
fn fields(outcome: &proto::Outcome) -> [(&'static str, Field); 8] {
    let proto::Outcome {
        fitness,
        lateral_drift,
        final_height,
        fell,
        tracking_rms_deg,
        tracking_max_deg,
        steps,
        wall_time_s: _,
        ref invalid,
    } = *outcome;
    [
        ("fitness", Field::Real(fitness)),
        ("lateral_drift", Field::Real(lateral_drift)),
        ("final_height", Field::Real(final_height)),
        ("fell", Field::Flag(fell)),
        ("tracking_rms_deg", Field::Real(tracking_rms_deg)),
        ("tracking_max_deg", Field::Real(tracking_max_deg)),
        ("steps", Field::Count(steps)),
        ("invalid", Field::Flag(!invalid.is_empty())),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(fitness: f64) -> proto::Outcome {
        proto::Outcome {
            fitness,
            lateral_drift: 0.01,
            final_height: 0.2,
            tracking_rms_deg: 1.0,
            tracking_max_deg: 2.0,
            steps: 360,
            wall_time_s: 0.5,
            ..Default::default()
        }
    }

    fn vote(name: &str, answer: Answer) -> Vote {
        Vote {
            worker: 0,
            who: FenceKey::of(name, "test"),
            answer,
            dispatched: Instant::now(),
        }
    }

    fn names(votes: &[Vote]) -> Vec<&str> {
        votes.iter().map(|v| v.who.name.as_str()).collect()
    }

    #[test]
    fn answers_agree_on_every_bit_but_the_wall_time() {
        let honest = outcome(0.25);
        let slower = proto::Outcome {
            wall_time_s: 9.0,
            ..honest.clone()
        };
        assert!(agree(&Ok(honest.clone()), &Ok(slower)));
        let one_ulp = proto::Outcome {
            fitness: f64::from_bits(honest.fitness.to_bits() + 1),
            ..honest.clone()
        };
        assert!(!agree(&Ok(honest.clone()), &Ok(one_ulp)));
        let negative_zero = proto::Outcome {
            lateral_drift: -0.0,
            ..outcome(0.25)
        };
        let zero = proto::Outcome {
            lateral_drift: 0.0,
            ..outcome(0.25)
        };
        assert!(
            !agree(&Ok(negative_zero), &Ok(zero)),
            "-0 and 0 differ in bits"
        );
        let fell = proto::Outcome {
            fell: true,
            ..honest.clone()
        };
        assert_eq!(
            difference(&Ok(fell), &Ok(honest.clone())).unwrap(),
            "fell = true where they found false"
        );
        let diverged: Answer = Err("diverged at step 9".into());
        assert!(agree(&diverged, &diverged.clone()));
        assert!(!agree(&diverged, &Err("diverged at step 10".into())));
        assert!(!agree(&diverged, &Ok(honest.clone())));
    }

    #[test]
    fn one_replica_takes_the_first_answer() {
        let mut ballot = Ballot::new(0);
        assert_eq!(ballot.wanted(), 1);
        let Tally::Agreed(verdict) = ballot.cast(vote("a", Ok(outcome(1.0)))) else {
            panic!("not settled by one answer");
        };
        assert_eq!(verdict.accepted.who.name, "a");
        assert!(verdict.confirmed.is_empty() && verdict.dissent.is_empty());
    }

    #[test]
    fn with_two_replicas_a_third_answer_decides_a_disagreement() {
        let mut ballot = Ballot::new(2);
        assert_eq!(ballot.wanted(), 2);
        assert!(matches!(
            ballot.cast(vote("liar", Ok(outcome(5.0)))),
            Tally::Open
        ));
        assert_eq!(ballot.wanted(), 1);
        assert!(ballot.answered_by(&FenceKey::of("liar", "test")));
        assert!(!ballot.answered_by(&FenceKey::of("liar", "another-fingerprint")));
        assert!(matches!(
            ballot.cast(vote("honest", Ok(outcome(0.3)))),
            Tally::Open
        ));
        assert_eq!(ballot.wanted(), 1);
        let Tally::Agreed(verdict) = ballot.cast(vote("judge", Ok(outcome(0.3)))) else {
            panic!("the third answer did not decide");
        };
        assert_eq!(verdict.accepted.who.name, "honest");
        assert_eq!(names(&verdict.confirmed), ["judge"]);
        assert_eq!(names(&verdict.dissent), ["liar"]);
        let task = proto::Task {
            run_id: "r".into(),
            round: 3,
            candidate: 1,
            ..Default::default()
        };
        assert_eq!(
            dissent_reason(&task, &verdict, &verdict.dissent[0]),
            "disagreed with honest and judge on candidate 1 of round 3 of run r: fitness = 5.0 \
             where they found 0.3"
        );
    }

    #[test]
    fn a_struck_answer_no_longer_counts() {
        let mut ballot = Ballot::new(2);
        ballot.cast(vote("liar", Ok(outcome(5.0))));
        ballot.cast(vote("honest", Ok(outcome(0.3))));
        ballot.strike(&FenceKey::of("liar", "test"));
        assert!(!ballot.answered_by(&FenceKey::of("liar", "test")));
        assert_eq!(ballot.wanted(), 1);
        let Tally::Agreed(verdict) = ballot.cast(vote("judge", Ok(outcome(0.3)))) else {
            panic!("not settled");
        };
        assert!(verdict.dissent.is_empty());
    }

    #[test]
    fn a_ballot_with_no_agreeing_pair_in_five_answers_is_hung() {
        let mut ballot = Ballot::new(2);
        for (i, name) in ["a", "b", "c", "d"].into_iter().enumerate() {
            assert!(matches!(
                ballot.cast(vote(name, Ok(outcome(i as f64)))),
                Tally::Open
            ));
        }
        let Tally::Hung(why) = ballot.cast(vote("e", Err("diverged".into()))) else {
            panic!("not hung");
        };
        assert_eq!(
            why,
            "got 5 answers (from a, b, c, d, e) and no 2 of them agree"
        );
    }

    #[test]
    fn three_replicas_need_three_agreeing_answers() {
        let mut ballot = Ballot::new(3);
        ballot.cast(vote("a", Ok(outcome(0.3))));
        ballot.cast(vote("liar", Ok(outcome(5.0))));
        assert!(matches!(
            ballot.cast(vote("b", Ok(outcome(0.3)))),
            Tally::Open
        ));
        assert_eq!(ballot.wanted(), 1);
        let Tally::Agreed(verdict) = ballot.cast(vote("c", Ok(outcome(0.3)))) else {
            panic!("not settled");
        };
        assert_eq!(names(&verdict.confirmed), ["b", "c"]);
        assert_eq!(names(&verdict.dissent), ["liar"]);
    }
}
