//! What a study's parameter is called on a chart: a JSON Pointer into the request read in the
//! spec's own vocabulary (`/channel/r1/s1/H/r1` is `P(r1 | r1, s1, H)`), a shorthand name with
//! its unit. A pointer of no known shape is shown as written.

/// The label of `parameter` on an axis or in a title.
pub fn axis_label(parameter: &str) -> String {
    match parameter {
        "lambda_bar" | "/stability/lambda_bar" => "contraction level lambda_bar".into(),
        "interval_s" | "/stability/interval_s" => "transmission interval (s)".into(),
        p if p.starts_with("scale.") => format!("{p} (factor)"),
        "weight" => "weight on communication".into(),
        p if p.starts_with('/') => pointer_label(p).unwrap_or_else(|| p.to_string()),
        p => p.to_string(),
    }
}

/// A pointer's label, where its shape is one the spec gives a meaning to.
fn pointer_label(pointer: &str) -> Option<String> {
    let tokens: Vec<String> = pointer[1..].split('/').map(unescape).collect();
    let t: Vec<&str> = tokens.iter().map(String::as_str).collect();
    match t.as_slice() {
        ["loops", i, rest @ ..] if i.parse::<usize>().is_ok() => {
            spec_label(rest).map(|label| format!("loops[{i}]: {label}"))
        }
        rest => spec_label(rest),
    }
}

/// The label of a path inside a spec (a single loop's request, or one loop of a floor).
fn spec_label(path: &[&str]) -> Option<String> {
    Some(match path {
        ["channel", r, s, p, to] => format!("P({to} | {r}, {s}, {p})"),
        ["environment", "transitions", s, a, to] => format!("Q({to} | {s}, {a})"),
        ["environment", "cost", s, a] => format!("control cost of ({s}, {a})"),
        ["comm_cost", r, s, p] => format!("communication cost of ({r}, {s}, {p})"),
        ["rates", i, field] | ["powers", i, field] if i.parse::<usize>().is_ok() => {
            format!("{}[{i}].{field}", path[0])
        }
        ["stability", "lambda_bar"] => "contraction level lambda_bar".into(),
        ["stability", "interval_s"] => "transmission interval (s)".into(),
        ["weight"] => "weight".into(),
        _ => return None,
    })
}

/// A pointer token as written in the spec (RFC 6901: `~1` is `/`, `~0` is `~`).
fn unescape(token: &str) -> String {
    token.replace("~1", "/").replace("~0", "~")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pointers_read_in_the_specs_vocabulary() {
        assert_eq!(axis_label("/channel/r1/s1/H/r1"), "P(r1 | r1, s1, H)");
        assert_eq!(
            axis_label("/environment/transitions/s1/go/s2"),
            "Q(s2 | s1, go)"
        );
        assert_eq!(
            axis_label("/environment/cost/s2/stay"),
            "control cost of (s2, stay)"
        );
        assert_eq!(
            axis_label("/loops/1/channel/good/aisle/high/bad"),
            "loops[1]: P(bad | good, aisle, high)"
        );
        assert_eq!(axis_label("/rates/0/cost"), "rates[0].cost");
        assert_eq!(
            axis_label("/stability/lambda_bar"),
            "contraction level lambda_bar"
        );
        assert_eq!(axis_label("interval_s"), "transmission interval (s)");
        // Escaped names, and shapes the spec gives no meaning to, as written.
        assert_eq!(axis_label("/channel/a~1b/s/p/c~0d"), "P(c~d | a/b, s, p)");
        assert_eq!(axis_label("/plant/A/0/1"), "/plant/A/0/1");
        assert_eq!(
            axis_label("/loops/x/channel/a/b/c/d"),
            "/loops/x/channel/a/b/c/d"
        );
    }
}
