//! The estimation of a channel from link logs, from a JSON body or a CSV log read line by line.

use std::collections::HashMap;

use crate::api::ApiError;
use crate::api::estimate::{EstimateRequest, EstimateResponse, LogNames, check_trace_length};
use crate::api::link_log::{CsvColumns, CsvQuery};
use crate::channel::{LinkCounts, TraceCursor};
use crate::model::{SizeLimits, ValidationError};

/// The estimate from a JSON request.
pub fn estimate(req: &EstimateRequest, limits: &SizeLimits) -> Result<EstimateResponse, ApiError> {
    let (names, prior, credibility, traces) = req.to_log(limits)?;
    let mut counts = LinkCounts::new(names.shape());
    for trace in &traces {
        let mut cursor = TraceCursor::default();
        for &slot in trace {
            counts.push(&mut cursor, slot);
        }
    }
    Ok(answer(&names, &counts, traces.len(), (prior, credibility)))
}

fn answer(
    names: &LogNames,
    counts: &LinkCounts,
    traces: usize,
    (prior, credibility): (f64, f64),
) -> EstimateResponse {
    let posterior = counts.posterior(prior, credibility);
    EstimateResponse::new(names, counts, traces, (prior, credibility), &posterior)
}

/// A CSV log being read: its names, its columns once the header is read, the counts so far and
/// where each trace stands.
pub struct CsvEstimate {
    query: CsvQuery,
    columns: Option<CsvColumns>,
    counts: LinkCounts,
    /// Each trace's cursor and the line it started on.
    traces: HashMap<String, (TraceCursor, usize)>,
    line: usize,
}

impl CsvEstimate {
    /// A log named by the query string `query`.
    pub fn new(query: &str, limits: &SizeLimits) -> Result<Self, ValidationError> {
        let query = CsvQuery::parse(query, limits)?;
        let counts = LinkCounts::new(query.names.shape());
        Ok(Self {
            query,
            columns: None,
            counts,
            traces: HashMap::new(),
            line: 0,
        })
    }

    /// Reads the next line (the header first); blank lines are skipped.
    pub fn line(&mut self, bytes: &[u8]) -> Result<(), ValidationError> {
        self.line += 1;
        let at = self.line;
        let text = std::str::from_utf8(bytes)
            .map_err(|_| ValidationError::new(format!("line {at}"), "is not valid UTF-8"))?;
        if text.trim().is_empty() {
            return Ok(());
        }
        let Some(columns) = self.columns else {
            if at > 1 {
                return Err(ValidationError::new(
                    "line 1",
                    "the header is missing: a CSV log starts with trace,state,action,power,rate",
                ));
            }
            self.columns = Some(CsvColumns::parse(text)?);
            return Ok(());
        };
        let (trace, slot) = columns.read(&self.query.names, at, text)?;
        let (cursor, _) = match self.traces.get_mut(trace) {
            Some(entry) => entry,
            None => self
                .traces
                .entry(trace.to_string())
                .or_insert((TraceCursor::default(), at)),
        };
        self.counts.push(cursor, slot);
        Ok(())
    }

    /// The estimate, once every line is read: every trace must have two slots at least.
    pub fn finish(self) -> Result<EstimateResponse, ApiError> {
        if self.columns.is_none() {
            return Err(ValidationError::new(
                "line 1",
                "the header is missing: a CSV log starts with trace,state,action,power,rate",
            )
            .into());
        }
        if self.traces.is_empty() {
            return Err(ValidationError::new("line 2", "the log has no slots").into());
        }
        let mut traces: Vec<(&String, &(TraceCursor, usize))> = self.traces.iter().collect();
        traces.sort_by_key(|(_, (_, line))| *line);
        for (name, (cursor, line)) in &traces {
            check_trace_length(&format!("line {line}: trace"), cursor.slots).map_err(|e| {
                ValidationError::new(e.field, format!("trace {name:?} {}", e.message))
            })?;
        }
        let q = &self.query;
        Ok(answer(
            &q.names,
            &self.counts,
            traces.len(),
            (q.prior, q.credibility),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(query: &str, text: &str) -> Result<EstimateResponse, ApiError> {
        let mut log = CsvEstimate::new(query, &SizeLimits::default())?;
        for line in text.lines() {
            log.line(line.as_bytes())?;
        }
        log.finish()
    }

    const NAMES: &str = "rates=r1,r2&powers=L,H&states=s1,s2";

    #[test]
    fn interleaved_traces_count_their_own_transitions() {
        let text = "trace,state,power,rate\na,s1,L,r1\nb,s2,H,r2\na,s1,L,r2\nb,s2,H,r2\n";
        let out = read(NAMES, text).unwrap();
        assert_eq!(out.traces, 2);
        assert_eq!(out.logged_slots, 4);
        assert_eq!(out.counts.channel["r1"]["s1"]["L"]["r2"], 1);
        assert_eq!(out.counts.channel["r2"]["s2"]["H"]["r2"], 1);
        assert_eq!(out.unobserved.len(), 6);
    }

    #[test]
    fn an_snr_column_gives_the_fastest_rate_it_meets() {
        let query = format!("{NAMES}&min_snr_db=0,6");
        let text = "trace,state,power,snr_db\na,s1,L,2.5\na,s1,L,6\na,s1,L,11\na,s1,L,0\n";
        let out = read(&query, text).unwrap();
        // 2.5 dB is r1, 6 and 11 dB are r2, 0 dB is r1 again.
        assert_eq!(out.counts.channel["r1"]["s1"]["L"]["r2"], 1);
        assert_eq!(out.counts.channel["r2"]["s1"]["L"]["r2"], 1);
        assert_eq!(out.counts.channel["r2"]["s1"]["L"]["r1"], 1);
        let below = read(&query, "trace,state,power,snr_db\na,s1,L,-3\na,s1,L,1\n");
        match below {
            Err(ApiError::InvalidField(v)) => assert_eq!(v.field, "line 2: snr_db"),
            other => panic!("{:?}", other.map(|o| o.traces)),
        }
    }

    #[test]
    fn refusals_name_the_line_and_column() {
        let field = |query: &str, text: &str| match read(query, text) {
            Err(ApiError::InvalidField(v)) => (v.field, v.message),
            other => panic!("{:?}", other.map(|o| o.traces)),
        };
        let (f, m) = field(NAMES, "trace,state,power,rate\na,s1,L,r1\na,s9,L,r1\n");
        assert_eq!(f, "line 3: state");
        assert!(m.starts_with("unknown state \"s9\""), "{m}");
        assert_eq!(field(NAMES, "a,s1,L,r1\na,s1,L,r2\n").0, "line 1");
        let (f, m) = field(
            NAMES,
            "trace,state,power,rate\na,s1,L,r1\nb,s1,L,r1\nb,s1,L,r2\n",
        );
        assert_eq!(f, "line 2: trace");
        assert!(m.starts_with("trace \"a\" has one slot"), "{m}");
        assert_eq!(
            field("rates=r1&powers=L", "trace,state,power,rate\n").0,
            "states"
        );
        assert_eq!(
            field(&format!("{NAMES}&credibility=1"), "").0,
            "credibility"
        );
    }
}
