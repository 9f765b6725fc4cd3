//! Link logs as CSV (`trace,state,action,power,rate`, a header required, one row per slot), read
//! line by line as they stream in; the names and their order come from the query string
//! (`?rates=r1,r2&powers=L,H&states=s1,s2&actions=stay,go`).

use super::estimate::{LogNames, PriorDto, posterior_parameters};
use super::format::percent_decode;
use crate::channel::Slot;
use crate::model::{SizeLimits, ValidationError};

/// What a CSV log's query string gives: the names, the prior and the credibility.
#[derive(Debug, Clone)]
pub struct CsvQuery {
    /// The names.
    pub names: LogNames,
    /// The Dirichlet prior's parameter.
    pub prior: f64,
    /// The intervals' probability.
    pub credibility: f64,
}

fn list(value: &str) -> Vec<String> {
    value
        .split(',')
        .map(|v| v.trim().to_string())
        .filter(|v| !v.is_empty())
        .collect()
}

fn number(name: &str, value: &str) -> Result<f64, ValidationError> {
    value
        .trim()
        .parse::<f64>()
        .map_err(|_| ValidationError::new(name, format!("{value:?} is not a number")))
}

impl CsvQuery {
    /// Reads `rates`, `powers`, `states`, `actions` (when logged), `min_snr_db` (one per rate,
    /// for `snr_db` columns), `prior` and `credibility` from a query string.
    pub fn parse(query: &str, limits: &SizeLimits) -> Result<Self, ValidationError> {
        let (mut rates, mut powers, mut states, mut actions) = (None, None, None, None);
        let (mut thresholds, mut prior, mut credibility) = (None, None, None);
        for pair in query.split('&').filter(|p| !p.is_empty()) {
            let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
            let value = percent_decode(value);
            match key {
                "rates" => rates = Some(list(&value)),
                "powers" => powers = Some(list(&value)),
                "states" => states = Some(list(&value)),
                "actions" => actions = Some(list(&value)),
                "min_snr_db" => {
                    thresholds = Some(
                        list(&value)
                            .iter()
                            .map(|v| number("min_snr_db", v))
                            .collect::<Result<Vec<_>, _>>()?,
                    )
                }
                "prior" => prior = Some(number("prior", &value)?),
                "credibility" => credibility = Some(number("credibility", &value)?),
                _ => {}
            }
        }
        let required = |name: &str, v: Option<Vec<String>>| {
            v.filter(|v| !v.is_empty()).ok_or_else(|| {
                ValidationError::new(
                    name,
                    format!(
                        "is missing from the query: a CSV log names its {name} there, in order \
                         (?{name}=a,b)"
                    ),
                )
            })
        };
        let rates = required("rates", rates)?;
        if let Some(t) = &thresholds
            && t.len() != rates.len()
        {
            return Err(ValidationError::new(
                "min_snr_db",
                format!("gives {} thresholds for {} rates", t.len(), rates.len()),
            ));
        }
        let names = LogNames::new(
            rates,
            thresholds,
            required("powers", powers)?,
            required("states", states)?,
            actions.filter(|a| !a.is_empty()),
            limits,
        )?;
        let (prior, credibility) =
            posterior_parameters(prior.map(|dirichlet| PriorDto { dirichlet }), credibility)
                .map_err(|e| match e.field.as_str() {
                    "prior.dirichlet" => ValidationError::new("prior", e.message),
                    _ => e,
                })?;
        Ok(Self {
            names,
            prior,
            credibility,
        })
    }
}

/// Where each column of a CSV log is, from its header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CsvColumns {
    trace: usize,
    state: usize,
    action: Option<usize>,
    power: usize,
    rate: Option<usize>,
    snr_db: Option<usize>,
    count: usize,
}

/// The header's text when it is missing or wrong.
const HEADER: &str = "trace,state,action,power,rate (action only when logged; snr_db in place of \
                      rate)";

impl CsvColumns {
    /// The columns of the header line (line 1).
    pub fn parse(header: &str) -> Result<Self, ValidationError> {
        let names: Vec<String> = header
            .split(',')
            .map(|c| c.trim().to_ascii_lowercase())
            .collect();
        let at = |name: &str| names.iter().position(|c| c == name);
        let missing = |what: &str| {
            ValidationError::new(
                "line 1",
                format!("the header is missing its {what} column: a CSV log starts with {HEADER}"),
            )
        };
        if at("trace").is_none() && at("state").is_none() {
            return Err(ValidationError::new(
                "line 1",
                format!("the header is missing: a CSV log starts with {HEADER}"),
            ));
        }
        let columns = Self {
            trace: at("trace").ok_or_else(|| missing("trace"))?,
            state: at("state").ok_or_else(|| missing("state"))?,
            action: at("action"),
            power: at("power").ok_or_else(|| missing("power"))?,
            rate: at("rate"),
            snr_db: at("snr_db"),
            count: names.len(),
        };
        if columns.rate.is_none() && columns.snr_db.is_none() {
            return Err(missing("rate (or snr_db)"));
        }
        Ok(columns)
    }

    /// One data line, `line` (numbered from 1 with the header), as its trace and its slot.
    pub fn read<'a>(
        &self,
        names: &LogNames,
        line: usize,
        text: &'a str,
    ) -> Result<(&'a str, Slot), ValidationError> {
        let cells: Vec<&str> = text.split(',').map(str::trim).collect();
        let at = format!("line {line}");
        if cells.len() != self.count {
            return Err(ValidationError::new(
                at,
                format!("has {} fields, the header {}", cells.len(), self.count),
            ));
        }
        let cell = |i: Option<usize>| i.map(|i| cells[i]).filter(|c| !c.is_empty());
        let snr_db = match cell(self.snr_db) {
            Some(v) => Some(number(&format!("{at}: snr_db"), v)?),
            None => None,
        };
        let slot = names.slot(
            &at,
            ": ",
            (cells[self.state], cell(self.action), cells[self.power]),
            (cell(self.rate), snr_db),
        )?;
        Ok((cells[self.trace], slot))
    }
}

/// Cuts a byte stream into lines as its chunks arrive: a line may span chunks.
#[derive(Debug, Default)]
pub struct LineSplitter {
    partial: Vec<u8>,
}

impl LineSplitter {
    /// Feeds `chunk`; `each` gets every line it completes (without its `\n` or `\r\n`).
    pub fn push(
        &mut self,
        chunk: &[u8],
        mut each: impl FnMut(&[u8]) -> Result<(), ValidationError>,
    ) -> Result<(), ValidationError> {
        let mut rest = chunk;
        while let Some(end) = rest.iter().position(|&b| b == b'\n') {
            let (line, tail) = rest.split_at(end);
            if self.partial.is_empty() {
                each(trim_cr(line))?;
            } else {
                self.partial.extend_from_slice(line);
                let whole = std::mem::take(&mut self.partial);
                each(trim_cr(&whole))?;
            }
            rest = &tail[1..];
        }
        self.partial.extend_from_slice(rest);
        Ok(())
    }

    /// The last line, when the stream does not end with a newline.
    pub fn finish(
        self,
        mut each: impl FnMut(&[u8]) -> Result<(), ValidationError>,
    ) -> Result<(), ValidationError> {
        if self.partial.is_empty() {
            Ok(())
        } else {
            each(trim_cr(&self.partial))
        }
    }
}

fn trim_cr(line: &[u8]) -> &[u8] {
    line.strip_suffix(b"\r").unwrap_or(line)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_whole_whatever_the_chunks() {
        let text = b"trace,state\r\na,s1\nb,s2\nc,s3";
        for cut in 1..text.len() {
            let mut lines = Vec::new();
            let mut splitter = LineSplitter::default();
            for chunk in text.chunks(cut) {
                splitter
                    .push(chunk, |l| {
                        lines.push(String::from_utf8(l.to_vec()).unwrap());
                        Ok(())
                    })
                    .unwrap();
            }
            splitter
                .finish(|l| {
                    lines.push(String::from_utf8(l.to_vec()).unwrap());
                    Ok(())
                })
                .unwrap();
            assert_eq!(
                lines,
                ["trace,state", "a,s1", "b,s2", "c,s3"],
                "chunks of {cut}"
            );
        }
    }
}
