//! Each operation's use case: validate the request into the core's types, run the core under
//! the context's stop, build the answer, judge it against `require`.

use std::time::{Duration, Instant};

use serde_json::Value;

use super::Context;
use super::require::gate;
use super::study::{
    Solved, base_document, breakpoints, mati_sweep, pareto, run_study, sweep_study, tradeoff_axis,
    tradeoff_study,
};
use crate::analysis::{
    CertificateReport, LevelVerdict, answer_mati, evaluate, policy_certificates,
};
use crate::api::ApiError;
use crate::api::codesign::{CodesignRequest, CodesignResponse};
use crate::api::mati::{MatiRequest, MatiResponse};
use crate::api::mati_sweep::MatiSweepResponse;
use crate::api::rayleigh::{RayleighRequest, RayleighResponse};
use crate::api::series::wire;
use crate::api::simulate::{
    SimulateMatiRequest, SimulateMatiResponse, SimulateMatiSweepRequest, SimulateRequest,
    SimulateResponse,
};
use crate::api::spec::check_box_rate_dtos;
use crate::api::stability::{StabilityRequest, StabilityResponse};
use crate::api::sweep::{SweepResponse, study_points};
use crate::api::tradeoff::{TradeoffRequest, TradeoffResponse};
use crate::channel::rayleigh_channel;

/// `codesign`.
pub fn codesign(req: CodesignRequest, cx: &Context) -> Result<CodesignResponse, ApiError> {
    let settings = cx.settings;
    let max_time = Duration::from_millis(settings.max_time_limit_ms);
    let input = req.to_input(&settings.limits, max_time)?;
    let started = Instant::now();
    let solved = input.solve(&cx.stop.control(input.options.time_limit))?;
    let out = CodesignResponse::new(&input, &solved, input.mati_s(&solved));
    if let Some(observe) = cx.on_solve {
        observe(&wire(out.method), &wire(out.status), started.elapsed());
    }
    gate(req.require.as_ref(), &out)?;
    Ok(out)
}

/// `stability`.
pub fn stability(req: StabilityRequest, cx: &Context) -> Result<StabilityResponse, ApiError> {
    let limits = cx.settings.limits;
    let max_time = Duration::from_millis(cx.settings.max_time_limit_ms);
    // Not used here, but a pasted co-design request's options must be valid ones.
    if let Some(options) = &req.options {
        options.to_options(max_time)?;
    }
    let spec = req.to_spec(&limits)?;
    let params = req.stability_params()?;
    let policy = req.policy.to_policy(&spec)?;
    let initial = req.initial(&spec)?;
    let eval = evaluate(&spec, &policy, initial)?;
    let certificates = match params.linear {
        Some(linear) => {
            check_box_rate_dtos(&req.rates, spec.rates())?;
            let c = policy_certificates(&spec, &policy, initial, linear.growth_rate)?;
            CertificateReport::new(&params, eval.required_lambda_bar, &c).map(|r| (c, r))
        }
        None => None,
    };
    let verdict = LevelVerdict::new(&params, &eval);
    let out = StabilityResponse::new(
        &spec,
        &params,
        &eval,
        &verdict,
        certificates.as_ref().map(|(c, r)| (c, r)),
    );
    gate(req.require.as_ref(), &out)?;
    Ok(out)
}

/// `mati`.
pub fn mati(req: MatiRequest, cx: &Context) -> Result<MatiResponse, ApiError> {
    let (l, zeta, question, names) = req.question(&cx.settings.limits)?;
    let answer = answer_mati(l, zeta, question)?;
    Ok(MatiResponse::new(&answer, names.as_ref()))
}

/// `rayleigh`.
pub fn rayleigh(req: RayleighRequest, cx: &Context) -> Result<RayleighResponse, ApiError> {
    let input = req.to_input(&cx.settings.limits)?;
    let channel = rayleigh_channel(&input.params)?;
    Ok(input.response(&channel))
}

/// `simulate`.
pub fn simulate(req: SimulateRequest, cx: &Context) -> Result<SimulateResponse, ApiError> {
    let settings = cx.settings;
    let sim = req.to_simulation(&settings.limits, settings.sim_limits())?;
    let (setup, report) = sim.run(req.interval_s, &cx.stop.control(Duration::MAX))?;
    let out = SimulateResponse::new(&sim, &setup, &report);
    gate(req.require.as_ref(), &out)?;
    Ok(out)
}

/// `simulate_mati`.
pub fn simulate_mati(
    req: SimulateMatiRequest,
    cx: &Context,
) -> Result<SimulateMatiResponse, ApiError> {
    let settings = cx.settings;
    let sim = req.to_simulation(&settings.limits, settings.sim_limits())?;
    let search = sim.empirical_mati(
        (req.lo_s, req.hi_s),
        req.tolerance,
        req.probes,
        &cx.stop.control(Duration::MAX),
    )?;
    let out = SimulateMatiResponse::new(&sim, &search);
    gate(req.require.as_ref(), &out)?;
    Ok(out)
}

/// `simulate_mati_sweep`.
pub fn simulate_mati_sweep(
    req: SimulateMatiSweepRequest,
    doc: &Value,
    cx: &Context,
) -> Result<MatiSweepResponse, ApiError> {
    mati_sweep(&req, doc, cx.settings, cx.stop.flag())
}

/// `sweep`.
pub fn sweep(
    req: crate::api::sweep::SweepRequest,
    doc: &Value,
    cx: &Context,
) -> Result<SweepResponse, ApiError> {
    let started = Instant::now();
    let base = base_document(doc, "sweep");
    let axes = req.axes(&base)?;
    let solved = run_study(
        &base,
        &axes,
        &sweep_study(&req),
        cx.settings,
        &cx.stop.flag(),
    )?;
    let out = SweepResponse::new(
        &axes,
        &solved.series,
        &solved.planned,
        &solved.answers,
        &solved.matis,
        started.elapsed(),
    );
    gate(req.require.as_ref(), &out)?;
    Ok(out)
}

/// `tradeoff`.
pub fn tradeoff(
    req: TradeoffRequest,
    doc: &Value,
    cx: &Context,
) -> Result<TradeoffResponse, ApiError> {
    let (settings, cancel) = (cx.settings, cx.stop.flag());
    let started = Instant::now();
    let t = &req.tradeoff;
    let base = base_document(doc, "tradeoff");
    let axes = [tradeoff_axis(&req, &base)?];
    let Solved {
        series,
        planned,
        answers,
        matis,
        deadline,
    } = run_study(&base, &axes, &tradeoff_study(&req), settings, &cancel)?;
    let breakpoints = breakpoints(&planned, &cancel, deadline);
    let pareto = t
        .pareto
        .as_ref()
        .map(|p| pareto(&base, p.steps, settings, &cancel, deadline))
        .transpose()?;
    let out = TradeoffResponse {
        against: t.against,
        series: series.iter().map(Into::into).collect(),
        points: study_points(&axes, &series, &planned, &answers, &matis),
        breakpoints,
        pareto,
        elapsed_ms: started.elapsed().as_secs_f64() * 1e3,
    };
    gate(req.require.as_ref(), &out)?;
    Ok(out)
}
