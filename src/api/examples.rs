//! The README's request examples, embedded so that the OpenAPI document shows one valid body per
//! endpoint (for people, generated clients and fuzzers alike).

use serde_json::Value;

fn parse(text: &str) -> Value {
    serde_json::from_str(text).expect("the embedded examples are JSON")
}

/// `/v1/mati`: the batch reactor's MATI at `lambda_bar` 0.64.
pub fn mati() -> Value {
    serde_json::json!({"L": 17.887, "zeta": 26.5415, "lambda_bar": 0.64})
}

/// `/v1/mati` with a plant: every certificate for the i.i.d. law of the paper's Fig. 3.
pub fn mati_certificates() -> Value {
    parse(include_str!(
        "../../examples/requests/mati-certificates-iid.json"
    ))
}

/// `/v1/stability`: the worked instance with a decentralised policy.
pub fn stability() -> Value {
    parse(include_str!(
        "../../examples/requests/stability-worked.json"
    ))
}

/// `/v1/codesign`: the worked instance, joint model, exact method.
pub fn codesign() -> Value {
    parse(include_str!("../../tests/fixtures/worked-instance.json"))
}

/// `POST /v1/jobs`: the worked instance's co-design as a job.
pub fn job() -> Value {
    parse(include_str!("../../examples/requests/job-codesign.json"))
}

/// `/v1/floor/codesign`: three loops on one floor (mathematics section 13's check instance).
pub fn floor_codesign() -> Value {
    parse(include_str!(
        "../../examples/requests/floor-three-loops.json"
    ))
}

/// `/v1/floor/sweep`: the three-loop floor's exact design as the first loop's interval grows.
pub fn floor_sweep() -> Value {
    parse(include_str!("../../examples/requests/floor-sweep.json"))
}

/// `/v1/floor/stability`: the three-loop floor under its exact design's policies.
pub fn floor_stability() -> Value {
    parse(include_str!("../../examples/requests/floor-stability.json"))
}

/// `/v1/codesign` under the almost-sure certificate of the batch reactor.
pub fn codesign_almost_sure() -> Value {
    parse(include_str!(
        "../../examples/requests/codesign-almost-sure.json"
    ))
}

/// `/v1/channels/rayleigh`: two rates, a shadowed and a clear state, two powers.
pub fn rayleigh() -> Value {
    parse(include_str!("../../examples/requests/rayleigh.json"))
}

/// `/v1/channels/estimate`: two short traces of the worked instance's link, actions logged.
pub fn estimate() -> Value {
    parse(include_str!("../../examples/requests/estimate.json"))
}

/// `/v1/simulate`: the batch reactor with the i.i.d. law of the paper's Fig. 3.
pub fn simulate() -> Value {
    parse(include_str!(
        "../../examples/requests/simulate-batch-reactor.json"
    ))
}

/// `/v1/simulate/mati`: the empirical MATI of the same loop.
pub fn simulate_mati() -> Value {
    parse(include_str!(
        "../../examples/requests/simulate-mati-batch-reactor.json"
    ))
}

/// `/v1/sweep`: the paper's fading sweep (Fig. 5), co-design against separation.
pub fn sweep() -> Value {
    parse(include_str!("../../examples/requests/sweep-fading.json"))
}

/// `/v1/tradeoff`: cost against the interval for the batch reactor over the worked instance's
/// channel, under Theorem 1 for the linear plant and the almost-sure certificate.
pub fn tradeoff() -> Value {
    parse(include_str!(
        "../../examples/requests/tradeoff-interval.json"
    ))
}

/// `/v1/simulate/mati/sweep`: the paper's Fig. 4, the batch reactor over a Markov rate chain
/// whose `P(r1 | r1)` goes from 0.2 to 0.7.
pub fn simulate_mati_sweep() -> Value {
    parse(include_str!(
        "../../examples/requests/simulate-mati-sweep-fig4.json"
    ))
}
