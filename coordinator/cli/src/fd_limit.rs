//! This process's open-file limit (RLIMIT_NOFILE) raised from its soft value to its hard one,
//! as servers commonly do at start: every worker session is a socket, and many systems' soft
//! limit (1,024) is far below the ten thousand sessions one coordinator serves. The hard limit,
//! which only the administrator raises (`ulimit -Hn`, systemd's `LimitNOFILE=`), stays the
//! bound; child processes inherit the raised limit.

use rustix::process::{Resource, Rlimit, getrlimit, setrlimit};

/// The soft limit before and after raising it (`u64::MAX`: unlimited).
#[derive(Debug, Clone, Copy)]
pub struct FdLimit {
    pub before: u64,
    pub now: u64,
}

/// Raises the soft open-file limit to the hard limit.
pub fn raise_to_hard() -> std::io::Result<FdLimit> {
    let limit = getrlimit(Resource::Nofile);
    let before = limit.current.unwrap_or(u64::MAX);
    let hard = limit.maximum.unwrap_or(u64::MAX);
    if before < hard {
        setrlimit(
            Resource::Nofile,
            Rlimit {
                current: limit.maximum,
                maximum: limit.maximum,
            },
        )?;
    }
    Ok(FdLimit {
        before,
        now: getrlimit(Resource::Nofile).current.unwrap_or(u64::MAX),
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_soft_limit_ends_at_the_hard_limit() {
        let limit = super::raise_to_hard().unwrap();
        let hard = rustix::process::getrlimit(rustix::process::Resource::Nofile).maximum;
        assert_eq!(limit.now, hard.unwrap_or(u64::MAX));
        assert!(limit.now >= limit.before);
    }
}
