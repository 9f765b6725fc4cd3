//! The empirical (necessary) MATI of the paper's Fig. 4: the largest interval at which at most a
//! tolerated share of the runs diverges, by bisection.

use super::run::RunSetup;
use super::simulate::{SimConfig, simulate};
use crate::control::Control;

/// How the search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SearchStatus {
    /// The answer lies between a stable and an unstable probe.
    Bracketed,
    /// Even the largest interval was stable.
    StableAtHi,
    /// Even the smallest interval was not.
    UnstableAtLo,
    /// Cancelled before the end.
    Cancelled,
}

/// The search's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct MatiSearch {
    /// How it ended.
    pub status: SearchStatus,
    /// Largest stable interval probed.
    pub stable: Option<f64>,
    /// Smallest unstable interval probed.
    pub unstable: Option<f64>,
    /// `(interval, diverged share)` of each probe, in order.
    pub probes: Vec<(f64, f64)>,
}

/// Bisects `[lo, hi]` with `probes` simulations of `setup_at(interval)`; every probe uses the same
/// seed. Assumes that a longer interval is never more stable, as the bound does.
pub fn empirical_mati<E>(
    setup_at: impl Fn(f64) -> Result<RunSetup, E>,
    (lo, hi): (f64, f64),
    tolerance: f64,
    probes: usize,
    config: SimConfig,
    control: &Control,
) -> Result<MatiSearch, E> {
    let mut out = MatiSearch {
        status: SearchStatus::Bracketed,
        stable: None,
        unstable: None,
        probes: Vec::new(),
    };
    let probe = |interval: f64, out: &mut MatiSearch| -> Result<Option<bool>, E> {
        let report = simulate(&setup_at(interval)?, config, control);
        if report.cancelled {
            return Ok(None);
        }
        let share = report.diverged_runs as f64 / report.runs.max(1) as f64;
        out.probes.push((interval, share));
        Ok(Some(share <= tolerance))
    };
    let cancelled = |mut out: MatiSearch| {
        out.status = SearchStatus::Cancelled;
        out
    };
    match probe(hi, &mut out)? {
        None => return Ok(cancelled(out)),
        Some(true) => {
            out.stable = Some(hi);
            out.status = SearchStatus::StableAtHi;
            return Ok(out);
        }
        Some(false) => out.unstable = Some(hi),
    }
    match probe(lo, &mut out)? {
        None => return Ok(cancelled(out)),
        Some(false) => {
            out.unstable = Some(lo);
            out.status = SearchStatus::UnstableAtLo;
            return Ok(out);
        }
        Some(true) => out.stable = Some(lo),
    }
    for _ in 2..probes {
        let (a, b) = (out.stable.unwrap_or(lo), out.unstable.unwrap_or(hi));
        let mid = 0.5 * (a + b);
        match probe(mid, &mut out)? {
            None => return Ok(cancelled(out)),
            Some(true) => out.stable = Some(mid),
            Some(false) => out.unstable = Some(mid),
        }
    }
    Ok(out)
}
