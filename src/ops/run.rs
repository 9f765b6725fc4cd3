//! Each operation's use case: validate the request into the core's types, run the core under
//! the context's stop, build the answer, judge it against `require`.

use std::time::{Duration, Instant};

use serde_json::Value;

use super::Context;
use super::floor_sweep::{plan_floor_sweep, solve_floor_sweep};
use super::require::gate;
use super::study::{
    Solved, base_document, breakpoints, mati_sweep, pareto, run_study, sweep_study, tradeoff_axis,
    tradeoff_study,
};
use crate::analysis::{
    CertificateReport, LevelVerdict, MatiQuestion, StabilityParams, answer_mati, evaluate,
    policy_certificates, posterior_certificates, posterior_chain_certificates,
};
use crate::api::ApiError;
use crate::api::codesign::{CodesignRequest, CodesignResponse};
use crate::api::floor::{
    FloorCodesignRequest, FloorCodesignResponse, FloorStabilityRequest, FloorStabilityResponse,
};
use crate::api::floor_sweep::{FloorSweepRequest, FloorSweepResponse, loop_names};
use crate::api::mati::{MatiRequest, MatiResponse};
use crate::api::mati_sweep::MatiSweepResponse;
use crate::api::posterior::{CredibleDto, PosteriorDto};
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
use crate::channel::ChannelPosterior;
use crate::channel::rayleigh_channel;
use crate::model::ValidationError;
use crate::solve::{CodesignInput, Credibility, IntervalTarget, Requirement, credible_codesign};

/// `codesign`.
pub fn codesign(req: CodesignRequest, cx: &Context) -> Result<CodesignResponse, ApiError> {
    let settings = cx.settings;
    let max_time = Duration::from_millis(settings.max_time_limit_ms);
    let input = req.to_input(&settings.limits, max_time)?;
    let credible = credible_request(&req, &input)?;
    let started = Instant::now();
    let control = cx.stop.control(input.options.time_limit);
    let out = match credible {
        None => {
            let solved = input.solve(&control)?;
            CodesignResponse::new(&input, &solved, input.mati_s(&solved))
        }
        Some((posterior, credibility, interval_s)) => {
            let d = credible_codesign(&input, &posterior, credibility, &control)?;
            let mut out = CodesignResponse::new(&input, &d.design, input.mati_s(&d.design));
            out.credible = Some(CredibleDto::new(&d, interval_s, &credibility));
            out
        }
    };
    if let Some(observe) = cx.on_solve {
        observe(&wire(out.method), &wire(out.status), started.elapsed());
    }
    gate(req.require.as_ref(), &out)?;
    Ok(out)
}

/// The posterior, credibility and interval of a credible co-design request, checked: `None`
/// without `channel_posterior`.
pub fn credible_request(
    req: &CodesignRequest,
    input: &CodesignInput,
) -> Result<Option<(ChannelPosterior, Credibility, f64)>, ValidationError> {
    let Some(dto) = &req.channel_posterior else {
        return Ok(None);
    };
    let level = dto.credibility.ok_or_else(|| {
        ValidationError::new(
            "channel_posterior.credibility",
            "is required in a co-design: the share of posterior draws in which the policy must \
             certify stability.interval_s",
        )
    })?;
    if !(level > 0.0 && level < 1.0) {
        return Err(ValidationError::new(
            "channel_posterior.credibility",
            format!("must lie strictly between 0 and 1, got {level}"),
        ));
    }
    let interval_s = match input.requirement {
        Requirement::AlmostSure {
            target: IntervalTarget::Interval(t),
            ..
        } => t,
        _ => {
            return Err(ValidationError::new(
                "channel_posterior",
                "a credible co-design is an almost-sure design for an interval: give \
                 stability.certificate almost_sure with interval_s",
            ));
        }
    };
    // The bisection judges up to 42 designs on the draws.
    let (posterior, samples, seed) = dto.to_posterior(&input.spec, 42)?;
    let credibility = Credibility {
        level,
        samples,
        seed,
    };
    Ok(Some((posterior, credibility, interval_s)))
}

/// `floor_codesign`.
pub fn floor_codesign(
    req: FloorCodesignRequest,
    cx: &Context,
) -> Result<FloorCodesignResponse, ApiError> {
    let settings = cx.settings;
    let max_time = Duration::from_millis(settings.max_time_limit_ms);
    let (floor, method, options) = req.to_input(&settings.limits, max_time)?;
    let started = Instant::now();
    let control = cx.stop.control(options.time_limit);
    let design = crate::solve::floor_codesign(
        &floor,
        method,
        &options,
        &control,
        &crate::solve::DefaultEngine::default(),
    );
    let out = FloorCodesignResponse::new(&floor, &design);
    if let Some(observe) = cx.on_solve {
        let method = format!("floor_{}", wire(out.method));
        observe(&method, &wire(out.status), started.elapsed());
    }
    Ok(out)
}

/// `floor_sweep`.
pub fn floor_sweep(
    req: FloorSweepRequest,
    doc: &Value,
    cx: &Context,
) -> Result<FloorSweepResponse, ApiError> {
    let started = Instant::now();
    let plan = plan_floor_sweep(&req, doc, cx.settings)?;
    solve_floor_sweep(
        &plan,
        loop_names(&req),
        cx.settings,
        &cx.stop.flag(),
        started,
    )
}

/// `floor_stability`.
pub fn floor_stability(
    req: FloorStabilityRequest,
    cx: &Context,
) -> Result<FloorStabilityResponse, ApiError> {
    let max_time = Duration::from_millis(cx.settings.max_time_limit_ms);
    // Not used here, but a pasted co-design request's options must be valid ones.
    if let Some(options) = &req.options {
        options.to_options(max_time)?;
    }
    let (floor, policy) = req.to_input(&cx.settings.limits)?;
    let checks = crate::solve::check_floor(&floor, &policy);
    Ok(FloorStabilityResponse::new(&floor, &checks))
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
    let mut out = StabilityResponse::new(
        &spec,
        &params,
        &eval,
        &verdict,
        certificates.as_ref().map(|(c, r)| (c, r)),
    );
    if let Some(dto) = &req.channel_posterior {
        if dto.credibility.is_some() {
            return Err(ValidationError::new(
                "channel_posterior.credibility",
                "is used by /v1/codesign; /v1/stability answers each certificate's \
                 probability_certified at stability.interval_s",
            )
            .into());
        }
        let (posterior, samples, seed) = dto.to_posterior(&spec, 1)?;
        let draws = (samples, seed);
        let p = posterior_certificates(&spec, &policy, initial, &params, &posterior, draws);
        out.posterior = Some(PosteriorDto::new(&p, seed, params.interval_s));
    }
    gate(req.require.as_ref(), &out)?;
    Ok(out)
}

/// `mati`.
pub fn mati(req: MatiRequest, cx: &Context) -> Result<MatiResponse, ApiError> {
    let (l, zeta, question, names) = req.question(&cx.settings.limits)?;
    let chain = match &question {
        MatiQuestion::Chain {
            lambdas,
            initial,
            linear,
            ..
        } => Some((lambdas.clone(), *initial, *linear)),
        _ => None,
    };
    let answer = answer_mati(l, zeta, question)?;
    let mut out = MatiResponse::new(&answer, names.as_ref());
    let posterior = names
        .as_ref()
        .map(|n| req.posterior(n))
        .transpose()?
        .flatten();
    if let (Some((posterior, draws, interval_s)), Some((lambdas, initial, linear))) =
        (posterior, chain)
    {
        let params = StabilityParams {
            growth: Some((l, zeta)),
            linear,
            interval_s,
            ..StabilityParams::default()
        };
        let p = posterior_chain_certificates(&lambdas, initial, &params, &posterior, draws);
        out.posterior = Some(PosteriorDto::new(&p, draws.1, interval_s));
    }
    Ok(out)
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
