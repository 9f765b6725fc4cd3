-- wrk script: POSTs the body in $JOBS_BODY until this thread has had $JOBS_PER_THREAD answers
-- (default: for as long as wrk runs), then stops; any answer but $JOBS_STATUS (default 202) is
-- counted and reported. (wrk may have a request in flight on each connection when a thread
-- stops: the jobs stored are counted by the caller.)
local f = assert(io.open(os.getenv("JOBS_BODY"), "rb"))
wrk.method = "POST"
wrk.body = f:read("*a")
f:close()
wrk.headers["Content-Type"] = "application/json"
local quota = tonumber(os.getenv("JOBS_PER_THREAD") or "") or math.huge
local expected = tonumber(os.getenv("JOBS_STATUS") or "") or 202
local threads = {}
function setup(thread) table.insert(threads, thread) end
function init(args) answers, refused = 0, 0 end
function response(status, headers, body)
  answers = answers + 1
  if status ~= expected then refused = refused + 1 end
  if answers >= quota then wrk.thread:stop() end
end
function done(summary, latency, requests)
  local total, bad = 0, 0
  for _, t in ipairs(threads) do
    total = total + t:get("answers")
    bad = bad + t:get("refused")
  end
  io.write(string.format("answers %d refused %d in %.2f s: %.0f/s\n", total, bad,
    summary.duration / 1e6, summary.requests / (summary.duration / 1e6)))
end
