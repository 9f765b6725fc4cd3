// A dashboard's view of the service: every operation of the README through a client generated
// from openapi/openapi.json (openapi-typescript + openapi-fetch), type-checked with `tsc --strict`
// and with no cast on any answer. Every answer is also checked at run time against its schema.
//
//   npm ci && npm run generate && npm run build && node dist/example.js http://localhost:8080
import createClient from "openapi-fetch";
import { readFileSync } from "node:fs";
import { Contract } from "./contract.js";
import type { components, paths } from "./schema.js";

type Job = components["schemas"]["JobDto"];

const base = process.argv[2] ?? "http://localhost:8080";
const root = new URL("../../../", import.meta.url).pathname;
const contract = new Contract(`${root}openapi/openapi.json`);
// JSON answers only (problems included): routes that also answer CSV or SVG would otherwise type
// their success as `... | string`; a call that wants those passes `parseAs: "text"`.
const client = createClient<paths, `application/${string}json`>({ baseUrl: base });
client.use(contract.middleware());

/** The answer of a call that must succeed; its error, typed as a problem, otherwise. */
function must<T>(reply: { data?: T; error?: unknown; response: Response }, what: string): T {
  if (reply.data === undefined) {
    throw new Error(`${what}: ${reply.response.status} ${JSON.stringify(reply.error)}`);
  }
  return reply.data;
}

const isJob = (data: object): data is Job => "links" in data && "state" in data;

/**
 * The route's own answer. Routes that take `Prefer: respond-async` document its 202 job beside
 * their 200 answer, so their `data` is `Answer | Job`; a call without `Prefer` gets the answer.
 * (An overload, not a cast: the signature callers see drops the job the body has ruled out.)
 */
function answer<D extends object>(reply: { data?: D; error?: unknown; response: Response }, what: string): Exclude<D, Job>;
function answer(reply: { data?: object; error?: unknown; response: Response }, what: string): object {
  const data = must(reply, what);
  if (isJob(data)) throw new Error(`${what}: a job, though this call did not ask for one`);
  return data;
}

function expect(holds: boolean, what: string): void {
  if (!holds) throw new Error(`FAIL ${what}`);
}

function ok(what: string): void {
  console.log(`ok   ${what}`);
}

const sleep = (ms: number) => new Promise((done) => setTimeout(done, ms));
const ended = (job: Job) => ["succeeded", "failed", "cancelled"].includes(job.state);

/** Polls a job until it has ended (at most 60 s). */
async function follow(job: Job): Promise<Job> {
  const deadline = Date.now() + 60_000;
  while (!ended(job)) {
    expect(Date.now() < deadline, `job ${job.id} ended within 60 s`);
    await sleep(50);
    job = must(await client.GET("/v1/jobs/{id}", { params: { path: { id: job.id } } }), "job");
  }
  return job;
}

const example = (name: string) => `${root}examples/requests/${name}`;
const worked = contract.load("CodesignRequest", `${root}tests/fixtures/worked-instance.json`);
const MATI = { L: 17.887, zeta: 26.5415 };

// Service.
const health = must(await client.GET("/healthz"), "healthz");
expect(health.status === "ok", "healthz is ok");
ok("GET /healthz");
const dashboard = must(await client.GET("/", { parseAs: "text" }), "dashboard");
expect(dashboard.includes("<html"), "the dashboard is HTML");
ok("GET / (the dashboard)");

// Analysis.
for (const body of [
  { ...MATI, lambda_bar: 0.64 },
  { ...MATI, interval_s: 0.01 },
  {
    ...MATI,
    rates: [
      { name: "r1", lambda: 1.0 },
      { name: "r2", lambda: 0.5 },
    ],
    pbar: { r1: { r1: 0.2, r2: 0.8 }, r2: { r1: 0.2, r2: 0.8 } },
  },
  contract.load("MatiRequest", example("mati-certificates-iid.json")),
]) {
  const mati = must(await client.POST("/v1/mati", { body }), "mati");
  expect(mati.regime.length > 0, "mati names its regime");
  ok(`POST /v1/mati: regime ${mati.regime}, MATI ${mati.mati_s ?? "none"} s`);
}
const logged = must(
  await client.POST("/v1/mati", { body: contract.load("MatiRequest", example("mati-posterior.json")) }),
  "mati over a logged chain",
);
const almostSure = logged.posterior?.probability_certified?.["almost_sure"];
expect(almostSure !== undefined && almostSure > 0.9, "the logged chain certifies 37 ms in most draws");
ok(`POST /v1/mati (pbar_posterior): 37 ms certified in ${almostSure} of the draws`);
const refused = await client.POST("/v1/mati", { body: { ...MATI, lambda_bar: 1.2 } });
expect(refused.response.status === 422, "lambda_bar 1.2 is refused");
expect(refused.error?.type === "urn:sdmc-codesign:problem:invalid-field", "as an invalid field");
expect(refused.error?.field === "lambda_bar", "naming lambda_bar");
ok(`POST /v1/mati 422 at ${refused.error?.field}: ${refused.error?.detail}`);

for (const name of ["stability-worked.json", "stability-certificates.json", "stability-posterior.json"]) {
  const body = contract.load("StabilityRequest", example(name));
  const stability = must(await client.POST("/v1/stability", { body }), name);
  ok(`POST /v1/stability (${name}): cost ${stability.cost.total}, required lambda_bar ${stability.required_lambda_bar}`);
}

// Channels.
const rayleigh = must(
  await client.POST("/v1/channels/rayleigh", { body: contract.load("RayleighRequest", example("rayleigh.json")) }),
  "rayleigh",
);
ok(`POST /v1/channels/rayleigh: ${Object.keys(rayleigh.channel).length} rates`);
const estimate = must(
  await client.POST("/v1/channels/estimate", { body: contract.load("EstimateRequest", example("estimate.json")) }),
  "estimate",
);
ok(`POST /v1/channels/estimate: ${estimate.logged_slots} slots in ${estimate.traces} traces`);
const fromCsv = must(
  await client.POST("/v1/channels/estimate", {
    params: { query: { rates: "r1,r2", powers: "L,H", states: "s1,s2", actions: "stay,go" } },
    headers: { "content-type": "text/csv" },
    body: readFileSync(`${root}examples/link-log.csv`, "utf8"),
    bodySerializer: (body) => (typeof body === "string" ? body : JSON.stringify(body)),
  }),
  "estimate from CSV",
);
ok(`POST /v1/channels/estimate (text/csv): ${fromCsv.logged_slots} slots`);

// Co-design: the worked instance's optimum, then the README's other co-designs.
const design = answer(await client.POST("/v1/codesign", { body: worked }), "codesign");
expect(design.status === "optimal", "the worked co-design is optimal");
expect(design.cost != null && Math.abs(design.cost - 1.502328) < 5e-7, "its cost is 1.5023280");
ok(`POST /v1/codesign: ${design.status}, cost ${design.cost?.toFixed(7)}`);
for (const name of ["codesign-almost-sure.json", "codesign-credible.json", "codesign-gate.json"]) {
  const body = contract.load("CodesignRequest", example(name));
  const other = answer(await client.POST("/v1/codesign", { body }), name);
  ok(`POST /v1/codesign (${name}): ${other.status}, cost ${other.cost}`);
}
const unmet = await client.POST("/v1/codesign", {
  body: contract.load("CodesignRequest", example("codesign-gate-unmet.json")),
});
expect(unmet.error?.type === "urn:sdmc-codesign:problem:requirement-not-met", "an unmet require is refused");
const refusedAnswer = unmet.error?.answer;
expect(refusedAnswer !== undefined && "model" in refusedAnswer, "the problem carries the co-design");
ok(`POST /v1/codesign 422: ${unmet.error?.unmet?.map((u) => u.requirement).join(", ")} unmet`);

// Simulation.
const simulated = answer(
  await client.POST("/v1/simulate", { body: contract.load("SimulateRequest", example("simulate-batch-reactor.json")) }),
  "simulate",
);
ok(`POST /v1/simulate: ${simulated.runs} runs, ${simulated.diverged_runs} diverged`);
for (const name of ["simulate-mati-batch-reactor.json", "simulate-mati-almost-sure.json"]) {
  const body = contract.load("SimulateMatiRequest", example(name));
  const found = answer(await client.POST("/v1/simulate/mati", { body }), name);
  ok(`POST /v1/simulate/mati (${name}): ${found.status}, bracket ${found.bracket_s.join("..")} s`);
}
const matiSweep = answer(
  await client.POST("/v1/simulate/mati/sweep", {
    body: contract.load("SimulateMatiSweepRequest", example("simulate-mati-sweep-fig4.json")),
  }),
  "simulate mati sweep",
);
ok(`POST /v1/simulate/mati/sweep: ${matiSweep.points.length} points`);

// Studies: JSON, and the same route as CSV or SVG with `parseAs: "text"`.
const fading = contract.load("SweepRequest", example("sweep-fading.json"));
const sweep = answer(await client.POST("/v1/sweep", { body: fading }), "sweep");
expect(sweep.points.every((p) => p.results.length > 0), "every point has its results");
ok(`POST /v1/sweep: ${sweep.points.length} points, first ${sweep.points[0]?.results[0]?.status}`);
const csv = must(
  await client.POST("/v1/sweep", { body: fading, headers: { accept: "text/csv" }, parseAs: "text" }),
  "sweep as CSV",
);
expect(csv.split("\n").length > sweep.points.length, "the CSV has a row per point");
const svg = must(
  await client.POST("/v1/sweep", {
    body: fading,
    params: { query: { plot: "policy" } },
    headers: { accept: "image/svg+xml" },
    parseAs: "text",
  }),
  "sweep as SVG",
);
expect(svg.startsWith("<svg"), "the chart is SVG");
ok("POST /v1/sweep as text/csv and image/svg+xml");
const gated = await client.POST("/v1/sweep", { body: contract.load("SweepRequest", example("sweep-gate.json")) });
expect(gated.response.status === 422 && gated.error?.unmet !== undefined, "the sweep's require is unmet");
answer(await client.POST("/v1/sweep", { body: contract.load("SweepRequest", example("sweep-gate-any.json")) }), "any");
ok("POST /v1/sweep with require: 422 for all, 200 for any");
const tradeoff = answer(
  await client.POST("/v1/tradeoff", { body: contract.load("TradeoffRequest", example("tradeoff-interval.json")) }),
  "tradeoff",
);
ok(`POST /v1/tradeoff: ${tradeoff.points.length} points against ${tradeoff.against}`);

// Floors.
for (const name of ["floor-three-loops.json", "floor-maximize-interval.json"]) {
  const body = contract.load("FloorCodesignRequest", example(name));
  const floor = answer(await client.POST("/v1/floor/codesign", { body }), name);
  ok(`POST /v1/floor/codesign (${name}): ${floor.status}, cost ${floor.cost}, ${floor.loops.length} loops`);
}
const floorStability = must(
  await client.POST("/v1/floor/stability", {
    body: contract.load("FloorStabilityRequest", example("floor-stability.json")),
  }),
  "floor stability",
);
ok(`POST /v1/floor/stability: all loops certified ${floorStability.all_loops_certified}`);
const floorSweepBody = contract.load("FloorSweepRequest", example("floor-sweep.json"));
const floorSweep = answer(await client.POST("/v1/floor/sweep", { body: floorSweepBody }), "floor sweep");
const floorCsv = must(
  await client.POST("/v1/floor/sweep", { body: floorSweepBody, headers: { accept: "text/csv" }, parseAs: "text" }),
  "floor sweep as CSV",
);
ok(`POST /v1/floor/sweep: ${floorSweep.points.length} points, ${floorCsv.trim().split("\n").length} CSV lines`);

// Jobs: the worked instance as a job, read back typed by its kind.
const submitted = must(await client.POST("/v1/jobs", { body: { kind: "codesign", request: worked } }), "submit");
const job = await follow(submitted);
expect(job.state === "succeeded", `the job succeeded (${job.state})`);
if (job.kind !== "codesign" || job.result == null) throw new Error("FAIL the job has its co-design");
const jobCost: number | null | undefined = job.result.cost;
expect(jobCost != null && Math.abs(jobCost - 1.502328) < 5e-7, "the job's cost is 1.5023280");
ok(`POST /v1/jobs (codesign): ${job.state}, result.cost ${jobCost?.toFixed(7)}`);
const events = must(
  await client.GET("/v1/jobs/{id}/events", { params: { path: { id: job.id } }, parseAs: "text" }),
  "events",
);
expect(events.includes("event: succeeded"), "the event stream ends succeeded");
ok("GET /v1/jobs/{id}/events");

// `Prefer: respond-async`: the same route answers 202 with a job, and `Location` names it.
const deferred = await client.POST("/v1/codesign", { body: worked, params: { header: { Prefer: "respond-async" } } });
expect(deferred.response.status === 202, "Prefer: respond-async answers 202");
const accepted = must(deferred, "respond-async");
if (!("state" in accepted)) throw new Error("FAIL the 202 is a job");
expect(deferred.response.headers.get("Location") === `/v1/jobs/${accepted.id}`, "Location names the job");
const asyncJob = await follow(accepted);
expect(asyncJob.kind === "codesign" && asyncJob.result?.cost != null, "the deferred co-design has its cost");
ok(`POST /v1/codesign (Prefer: respond-async): 202, job ${asyncJob.state}`);

const long = must(
  await client.POST("/v1/jobs", {
    body: contract.load("SubmitJobRequest", example("job-simulate-long.json")),
    params: { header: { "Idempotency-Key": "client-example-long-simulation" } },
  }),
  "long simulation",
);
const cancelled = must(
  await client.DELETE("/v1/jobs/{id}", { params: { path: { id: long.id } } }),
  "cancel",
);
expect(cancelled.cancel_requested, "the cancellation is recorded");
ok(`DELETE /v1/jobs/{id}: ${(await follow(cancelled)).state}`);
const page = must(
  await client.GET("/v1/jobs", { params: { query: { state: "succeeded", limit: 10 } } }),
  "job list",
);
expect(page.jobs.every((j) => j.state === "succeeded"), "the list holds succeeded jobs only");
ok(`GET /v1/jobs?state=succeeded: ${page.jobs.length} jobs`);

console.log(`client: every operation ran; ${contract.checked} JSON answers matched their schemas`);
