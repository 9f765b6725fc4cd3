//! The command line's arguments.

use crate::api::{Format, PlotQuery};
use crate::ops::{OPERATIONS, Operation};

/// What the command line asks for.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Run the service, on this address when one is given.
    Serve(Option<String>),
    /// Print the OpenAPI document.
    OpenApi,
    /// Print the usage.
    Help,
    /// Print the version.
    Version,
    /// Answer one request.
    OneShot(OneShot),
}

/// One request answered without a server.
#[derive(Debug, Clone, PartialEq)]
pub struct OneShot {
    /// The operation.
    pub operation: Operation,
    /// The request file; `-` is standard input.
    pub input: String,
    /// The form of the answer.
    pub format: Format,
    /// The chart or table options (`--plot`, `--series`, `--layout`).
    pub query: PlotQuery,
    /// Where the answer goes; standard output when `None` or `-`.
    pub output: Option<String>,
    /// `estimate` only: the input is a CSV link log, named by this query string (as the
    /// route's: `rates=r1,r2&powers=L,H&states=s1,s2`).
    pub csv_query: Option<String>,
}

/// The usage text: the commands, the operations with what each does, and the exit codes.
pub fn usage() -> String {
    let mut out = String::from(
        "usage: sdmc-codesign [serve] [--addr HOST:PORT]   run the service (default 127.0.0.1:8080, env SDMC_ADDR)\n\
         \x20      sdmc-codesign COMMAND FILE|- [--format json|csv|svg] [--plot P] [--series S]\n\
         \x20                  [--layout wide|long] [-o OUT]\n\
         \x20                                                answer one request without a server\n\
         \x20      sdmc-codesign openapi                      print the OpenAPI document\n\
         \x20      sdmc-codesign --help | --version\n\
         \n\
         commands (each answers its route's request body, byte for byte as the route does):\n",
    );
    for op in OPERATIONS {
        let name = op.name().replace('_', "-");
        out.push_str(&format!("  {name:<22}{:<26}{}\n", op.path(), op.summary()));
    }
    out.push_str(
        "\n\
         --format csv|svg works where the route answers in those forms (sweep, tradeoff, simulate...);\n\
         --plot and --series pick the chart as the route's ?plot= and ?series= do; --layout long\n\
         gives a study's CSV one row per (point, series, quantity), as ?layout=long does.\n\
         estimate LOG.csv --csv 'rates=r1,r2&powers=L,H&states=s1,s2' reads a CSV link log, named as\n\
         the route's query names it.\n\
         Limits come from the same SDMC_* variables as the service's.\n\
         \n\
         exit status: 0 answered (whatever the solve's status); 2 bad input (the problem document\n\
         on stderr, as the route's body); 3 the answer misses the request's `require` (the\n\
         requirement-not-met problem, with the answer inside, on stderr); 1 anything else.",
    );
    out
}

/// Reads the arguments (without the program's name).
pub fn parse_args(args: &[String]) -> Result<Command, String> {
    let mut rest = args;
    match rest.first().map(String::as_str) {
        Some("openapi") if rest.len() == 1 => return Ok(Command::OpenApi),
        Some("-h" | "--help" | "help") => return Ok(Command::Help),
        Some("-V" | "--version") => return Ok(Command::Version),
        Some("serve") => rest = &rest[1..],
        Some(name) => {
            if let Some(op) = Operation::from_name(&name.replace('-', "_")) {
                return one_shot(op, &rest[1..]).map(Command::OneShot);
            }
        }
        None => {}
    }
    match rest {
        [] => Ok(Command::Serve(None)),
        [flag, addr] if flag == "--addr" => Ok(Command::Serve(Some(addr.clone()))),
        [flag] if flag.starts_with("--addr=") => {
            Ok(Command::Serve(Some(flag["--addr=".len()..].to_string())))
        }
        _ => Err(format!("unexpected arguments {rest:?}\n{}", usage())),
    }
}

fn one_shot(operation: Operation, args: &[String]) -> Result<OneShot, String> {
    let mut input = None;
    let mut format = Format::Json;
    let mut query = PlotQuery::default();
    let mut output = None;
    let mut csv_query = None;
    let mut it = args.iter();
    while let Some(arg) = it.next() {
        let (flag, inline) = match arg.split_once('=') {
            Some((f, v)) if f.starts_with("--") => (f, Some(v.to_string())),
            _ => (arg.as_str(), None),
        };
        let mut value = |name: &str| {
            inline
                .clone()
                .or_else(|| it.next().cloned())
                .ok_or_else(|| format!("{name} needs a value"))
        };
        match flag {
            "--format" | "-f" => {
                format = match value(flag)?.as_str() {
                    "json" => Format::Json,
                    "csv" => Format::Csv,
                    "svg" => Format::Svg,
                    other => return Err(format!("--format: json, csv or svg, got {other:?}")),
                }
            }
            "--plot" => query.plot = Some(value(flag)?),
            "--series" => query.series = Some(value(flag)?),
            "--layout" => query.layout = Some(value(flag)?),
            "--output" | "-o" => output = Some(value(flag)?),
            "--csv" if operation == Operation::Estimate => csv_query = Some(value(flag)?),
            _ if input.is_none() && (arg == "-" || !arg.starts_with('-')) => {
                input = Some(arg.clone())
            }
            _ => return Err(format!("unexpected argument {arg:?}\n{}", usage())),
        }
    }
    let input = input.ok_or_else(|| {
        format!(
            "{} needs a request file (or - for standard input)",
            operation.name().replace('_', "-")
        )
    })?;
    Ok(OneShot {
        operation,
        input,
        format,
        query,
        output,
        csv_query,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(str::to_string).collect()
    }

    #[test]
    fn operations_are_commands_with_their_options() {
        let Ok(Command::OneShot(one)) = parse_args(&args(
            "sweep fig5.json --format svg --plot=mati --layout long -o fig5.svg",
        )) else {
            panic!("a one-shot command");
        };
        assert_eq!(one.operation, Operation::Sweep);
        assert_eq!(one.input, "fig5.json");
        assert_eq!(one.format, Format::Svg);
        assert_eq!(one.query.plot.as_deref(), Some("mati"));
        assert_eq!(one.query.layout.as_deref(), Some("long"));
        assert_eq!(one.output.as_deref(), Some("fig5.svg"));
        let Ok(Command::OneShot(one)) = parse_args(&args("simulate-mati -")) else {
            panic!("a one-shot command");
        };
        assert_eq!(one.operation, Operation::SimulateMati);
        assert_eq!(one.input, "-");
        let Ok(Command::OneShot(one)) = parse_args(&args("estimate log.csv --csv rates=r1,r2"))
        else {
            panic!("a one-shot command");
        };
        assert_eq!(one.csv_query.as_deref(), Some("rates=r1,r2"));
        assert!(parse_args(&args("codesign a.json --csv rates=r1")).is_err());
    }

    #[test]
    fn the_service_is_the_default_and_bad_arguments_are_refused() {
        assert_eq!(parse_args(&[]), Ok(Command::Serve(None)));
        assert_eq!(
            parse_args(&args("serve --addr 0.0.0.0:9000")),
            Ok(Command::Serve(Some("0.0.0.0:9000".into())))
        );
        assert_eq!(parse_args(&args("openapi")), Ok(Command::OpenApi));
        assert!(
            parse_args(&args("codesign"))
                .unwrap_err()
                .contains("needs a request file")
        );
        assert!(parse_args(&args("codesign a.json --format pdf")).is_err());
        assert!(parse_args(&args("codesign a.json b.json")).is_err());
        assert!(parse_args(&args("frobnicate")).is_err());
    }

    #[test]
    fn the_usage_lists_every_operation() {
        let text = usage();
        for op in OPERATIONS {
            assert!(text.contains(op.path()), "{} missing", op.path());
        }
    }
}
