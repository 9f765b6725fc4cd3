//! One request answered without a server: the file is read as the route reads its body, the
//! operations table answers it, and the answer is written exactly as the route sends it.

use std::io::{Read, Write};
use std::process::ExitCode;

use super::OneShot;
use crate::api::{ApiError, Problem};
use crate::config::Settings;
use crate::control::Stop;
use crate::ops::estimate::CsvEstimate;
use crate::ops::{Answer, Context, Rendered, Request};

/// Exit status of a request that could not be answered: bad input, a problem document on
/// standard error (the status in it is the one the route gives).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit status of an answer that misses the request's `require`.
pub const EXIT_REQUIREMENT_NOT_MET: u8 = 3;
/// Exit status of a failure of the program itself (a file it cannot write, a bug).
pub const EXIT_FAILED: u8 = 1;

/// Answers `one` under `settings`: the answer on standard output (or in `one.output`), a
/// problem on standard error.
pub fn run_oneshot(one: &OneShot, settings: &Settings) -> ExitCode {
    if let Some(query) = &one.csv_query {
        let answered = estimate_csv(&one.input, query, settings)
            .and_then(|a| Answer::json(a).render(one.format, &one.query));
        return finish(one, answered);
    }
    let body = match read_input(&one.input) {
        Ok(body) => body,
        Err(e) => {
            eprintln!("sdmc-codesign: reading {}: {e}", one.input);
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let stop = Stop::new();
    let cx = Context {
        settings,
        stop: &stop,
        on_solve: None,
    };
    let rendered = Request::parse(one.operation, &body)
        .and_then(|request| request.answer(&cx))
        .and_then(|answer| answer.render(one.format, &one.query));
    finish(one, rendered)
}

/// Writes the answer, or the problem, and says how the command ended.
fn finish(one: &OneShot, rendered: Result<Rendered, ApiError>) -> ExitCode {
    match rendered {
        Ok(rendered) => match write_output(one.output.as_deref(), &rendered.body) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("sdmc-codesign: writing the answer: {e}");
                ExitCode::from(EXIT_FAILED)
            }
        },
        Err(e) => {
            let code = exit_code(&e);
            let (problem, _) = e.problem();
            eprintln!("{}", problem_json(&problem));
            ExitCode::from(code)
        }
    }
}

/// The estimate of the CSV link log at `path` (`-`: standard input), read line by line.
fn estimate_csv(
    path: &str,
    query: &str,
    settings: &Settings,
) -> Result<crate::api::estimate::EstimateResponse, ApiError> {
    use std::io::BufRead;
    let mut log = CsvEstimate::new(query, &settings.limits)?;
    let reader: Box<dyn BufRead> = if path == "-" {
        Box::new(std::io::stdin().lock())
    } else {
        let file = std::fs::File::open(path)
            .map_err(|e| ApiError::MalformedJson(format!("reading {path}: {e}")))?;
        Box::new(std::io::BufReader::new(file))
    };
    for line in reader.split(b'\n') {
        let line = line.map_err(|e| ApiError::MalformedJson(format!("reading {path}: {e}")))?;
        log.line(line.strip_suffix(b"\r").unwrap_or(&line))?;
    }
    log.finish()
}

/// The exit status of a failure.
pub fn exit_code(e: &ApiError) -> u8 {
    match e {
        ApiError::RequirementNotMet { .. } => EXIT_REQUIREMENT_NOT_MET,
        ApiError::Internal(_) => EXIT_FAILED,
        _ => EXIT_BAD_INPUT,
    }
}

fn problem_json(problem: &Problem) -> String {
    serde_json::to_string(problem).unwrap_or_default()
}

fn read_input(path: &str) -> std::io::Result<Vec<u8>> {
    if path == "-" {
        let mut body = Vec::new();
        std::io::stdin().read_to_end(&mut body)?;
        Ok(body)
    } else {
        std::fs::read(path)
    }
}

fn write_output(path: Option<&str>, body: &[u8]) -> std::io::Result<()> {
    match path {
        None | Some("-") => {
            let mut out = std::io::stdout().lock();
            out.write_all(body)?;
            out.flush()
        }
        Some(path) => std::fs::write(path, body),
    }
}
