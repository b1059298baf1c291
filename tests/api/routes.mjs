// Every route of the API, and every error status a request can earn, sent through a validating
// proxy (prism proxy --errors) in front of a real a3pd: each answer must reach the client as the
// daemon gave it, i.e. match the description. A request the description itself calls invalid is
// refused by prism (422, its own problem); it is then sent to the daemon directly, which must
// refuse it too, with the expected status: the schemas and the server agree on the rules.
//
//   node routes.mjs PROXY_URL DAEMON_URL ADMIN_TOKEN
//
// Prints one line per case and a summary; exit 1 on any mismatch or violation.

const [proxy, daemon, admin] = process.argv.slice(2);
const task = '/v1/robots/pr2/tasks/corridor';
const other = '/v1/robots/pr2/tasks/other';

let failures = 0;
const seen = new Map(); // status -> count
let cases = 0;

async function send(base, { method = 'GET', path, body, type, token = admin }) {
  const headers = {};
  if (token) headers.Authorization = `Bearer ${token}`;
  if (body !== undefined) headers['Content-Type'] = type ?? 'application/json';
  const r = await fetch(base + path, { method, headers, body });
  const text = await r.text();
  let json;
  try { json = JSON.parse(text); } catch { json = undefined; }
  return { status: r.status, type: r.headers.get('content-type') ?? '', json, text };
}

const fromPrism = (r) => typeof r.json?.type === 'string' && r.json.type.startsWith('https://stoplight.io/prism/errors#');

async function check(name, req, expect) {
  cases++;
  const r = await send(proxy, req);
  let verdict = 'ok';
  let status = r.status;
  if (fromPrism(r)) {
    if (r.json.type.endsWith('#UNPROCESSABLE_ENTITY') && expect >= 400 && expect < 500) {
      // The description refuses it; the daemon must refuse it too.
      const direct = await send(daemon, req);
      status = direct.status;
      verdict = direct.status === expect ? 'refused by the description and the daemon' : `daemon answered ${direct.status}`;
      if (direct.status !== expect) failures++;
    } else {
      verdict = `prism: ${r.json.title} ${JSON.stringify(r.json.validation ?? r.json.detail)}`;
      failures++;
    }
  } else if (r.status !== expect) {
    verdict = `expected ${expect}: ${r.text.slice(0, 200)}`;
    failures++;
  }
  seen.set(status, (seen.get(status) ?? 0) + 1);
  console.log(`${verdict === 'ok' || verdict.startsWith('refused') ? 'PASS' : 'FAIL'} ${String(status).padEnd(3)} ${name}${verdict === 'ok' ? '' : ` (${verdict})`}`);
  return r;
}

// Tokens for the role checks.
const reader = (await send(daemon, { method: 'POST', path: '/v1/tokens', body: JSON.stringify({ role: 'reader' }) })).json.token;
const robot3 = (await send(daemon, { method: 'POST', path: '/v1/tokens', body: JSON.stringify({ role: 'robot:pr3', name: 'pr3' }) })).json;

const outcome = (state, approach, duration, extra = {}) => ({ state, approach, duration, ...extra });

// A task whose risk curve outlives any budget: a cycle of 200 states (G_i -a-> G_i+1, G_i -b->
// G_i-1), set up on the daemon directly. Its 1,001-point curve takes far longer than the
// daemon's --query-budget of 1 s here, while every other question takes milliseconds.
{
  const g = (i) => `G${1000 + i}`;
  const cycle = [];
  for (let i = 0; i < 200; i++) {
    for (let k = 0; k < 5; k++) {
      cycle.push(outcome(g(i), 'a', 10 + 0.1 * k, i + 1 < 200 ? { next_state: g(i + 1) } : { end: true }));
      cycle.push(outcome(g(i), 'b', 5 + 0.1 * k, { next_state: g(Math.max(0, i - 1)) }));
    }
  }
  const r = await send(daemon, { method: 'POST', path: '/v1/robots/pr2/tasks/cycle/outcomes', body: JSON.stringify({ outcomes: cycle }) });
  if (r.status !== 200) throw new Error(`the cycle was not stored: ${r.text}`);
  await send(daemon, { method: 'PUT', path: '/v1/robots/pr2/tasks/cycle', body: JSON.stringify({ start: g(0) }) });
}
const post = (path, body, extra = {}) => ({ method: 'POST', path, body: JSON.stringify(body), ...extra });

// Health and description.
await check('liveness', { path: '/healthz', token: '' }, 200);
await check('readiness', { path: '/readyz', token: '' }, 200);
await check('metrics', { path: '/metrics' }, 200);
await check('openapi.json', { path: '/v1/openapi.json', token: '' }, 200);

// Writes.
await check('one outcome', post(`${task}/outcomes`, outcome('START', 'tuck', 20.5, { report_id: 'r-1' })), 200);
await check('a batch', post(`${task}/outcomes`, { outcomes: [outcome('START', 'keep', 2.1), outcome('START', 'tuck', 19.8)] }), 200);
await check('the batch again: duplicates', post(`${task}/outcomes`, outcome('START', 'tuck', 20.5, { report_id: 'r-1' })), 200);
await check('an episode', post(`${task}/episodes`, { episode: 'e-1', steps: [outcome('START', 'tuck', 20), outcome('NAV_PACKED', 'auto', 61), outcome('TASK', 'auto', 30)] }), 200);
await check('a definition without outcomes', { method: 'PUT', path: '/v1/robots/pr2/tasks/empty', body: JSON.stringify({ profile: 'robust' }) }, 200);
await check('a definition', { method: 'PUT', path: other, body: JSON.stringify({ profile: 'paper', start: 'S', states: [{ state: 'S', approaches: ['a', 'b'] }] }) }, 200);
await check('csv import', { method: 'POST', path: '/v1/import?mode=skip', type: 'text/csv', body: 'robot,task,state,approach,duration\npr2,corridor,START,keep,2.2\npr2,corridor,START,keep,-1\n' }, 200);
await check('ndjson import', { method: 'POST', path: '/v1/import', type: 'application/x-ndjson', body: '{"robot":"pr2","task":"corridor","state":"START","approach":"tuck","duration":20.2}\n{"robot":"pr2","task":"corridor","state":"START","approach":"keep","duration":1.9}\n' }, 200);

// Reads and decisions.
for (const [name, path] of [
  ['robots', '/v1/robots'], ['robots, a page', '/v1/robots?limit=1'], ['summary', '/v1/summary?limit=5'],
  ['tasks', '/v1/robots/pr2/tasks'], ['task', task], ['table', `${task}/table`], ['history', `${task}/history`],
  ['decision', `${task}/decision?state=START&risk=0`], ['decision with a deadline', `${task}/decision?state=START&risk=0.5&deadline=200`],
  ['decision, explored', `${task}/decision?state=START&risk=1&explore=true`],
  ['explore', `${task}/explore?state=START`], ['explore, greedy by risk', `${task}/explore?state=START&greedy=risk&risk=0.2&u1=0.5&u2=0.5`],
  ['policy', `${task}/policy?risk=1`], ['risk curve', `${task}/risk-curve?steps=5`],
  ['history, a page', `${task}/history?limit=2`], ['history since', `${task}/history?since=2026-01-01T00:00:00Z`],
  ['fleet', '/v1/tasks/corridor/fleet?risk=0'], ['fleet, a page', '/v1/tasks/corridor/fleet?limit=1'],
  ['a cache-buster', '/v1/summary?_=1765880000000'],
]) {
  await check(name, { path }, 200);
}
// An approach the definition names and nobody tried: exploration picks it sooner or later, and
// the answer (untried, no figures) must match the description too.
await check('an outcome of approach a', post(`${other}/outcomes`, outcome('S', 'a', 4, { end: true })), 200);
let untried = false;
for (let i = 0; i < 40 && !untried; i++) {
  const r = await check('decision, explore=1', { path: `${other}/decision?state=S&risk=1&explore=1` }, 200);
  untried = r.json?.untried === true;
}
if (!untried) { console.log('FAIL the untried answer never came'); failures++; }
await check('tokens', { path: '/v1/tokens' }, 200);
await check('a token made', post('/v1/tokens', { role: 'reader', name: 'dash' }), 201);

// Errors the description cannot see (valid requests the daemon refuses) and those it can.
// (Repeated keys are refused too, but a proxy re-encodes the body and drops them: the C++
// BadInputTest sends them to the daemon directly.)
await check('400 greedy=risk without risk', { path: `${task}/explore?state=START&greedy=risk` }, 400);
await check('400 a plain outcome without an episode', post(`${task}/outcomes`, { state: 'S', duration: 1 }), 400);
await check('400 a bad cursor', { path: '/v1/robots?cursor=..%2F..' }, 400);
await check('400 risk out of range', { path: `${task}/policy?risk=2` }, 400);
await check('400 a negative duration', post(`${task}/outcomes`, outcome('S', 'a', -1)), 400);
await check('400 a strict import with a bad row', { method: 'POST', path: '/v1/import', type: 'text/csv', body: 'robot,task,state,approach,duration\npr2,corridor,START,keep,x\n' }, 400);
await check('400 a history since no time', { path: `${task}/history?since=yesterday` }, 400);
await check('404 a fleet of nobody', { path: '/v1/tasks/nobody/fleet' }, 404);
// The change stream never ends, so it is read from the daemon directly (a proxy waits for the
// end of an answer): its type and first frame.
{
  cases++;
  const ac = new AbortController();
  const r = await fetch(`${daemon}/v1/events`, { headers: { Authorization: `Bearer ${admin}` }, signal: ac.signal });
  const first = new TextDecoder().decode((await r.body.getReader().read()).value);
  ac.abort();
  const ok = r.status === 200 && r.headers.get('content-type') === 'text/event-stream' && first.startsWith('retry: ');
  console.log(`${ok ? 'PASS' : 'FAIL'} 200 the change stream (text/event-stream, direct)`);
  if (!ok) failures++;
  seen.set(200, (seen.get(200) ?? 0) + 1);
}
await check('400 an unknown parameter', { path: `${task}/table?frobnicate=1` }, 400);
await check('401 no token', { path: `${task}/table`, token: '' }, 401);
await check('401 a wrong token', { path: `${task}/table`, token: 'a3p_' + 'x'.repeat(43) }, 401);
await check('403 a reader writes', post(`${task}/outcomes`, outcome('START', 'tuck', 20), { token: reader }), 403);
await check('403 a robot writes another', post(`${task}/outcomes`, outcome('START', 'tuck', 20), { token: robot3.token }), 403);
await check('403 a robot lists tokens', { path: '/v1/tokens', token: robot3.token }, 403);
await check('404 no such task', { path: '/v1/robots/pr2/tasks/nothing/table' }, 404);
await check('404 no outcomes in that state', { path: `${task}/decision?state=NOWHERE&risk=1` }, 404);
await check('404 no such token', { method: 'DELETE', path: '/v1/tokens/000000000000' }, 404);
await check('409 a policy before any outcome', { path: '/v1/robots/pr2/tasks/empty/policy?risk=1' }, 409);
await check('413 a body over --max-body (1 MiB here)', post(`${task}/outcomes`, { outcomes: Array.from({ length: 9000 }, (_, i) => outcome('START', 'tuck', 20 + i / 1000, { report_id: `big-${i}-${'x'.repeat(64)}` })) }), 413);
await check('415 not JSON', { method: 'POST', path: `${task}/outcomes`, type: 'text/plain', body: '{"state":"S","approach":"a","duration":1}' }, 415);
await check('503 over the query budget', { path: '/v1/robots/pr2/tasks/cycle/risk-curve?steps=1001' }, 503);

// Deletes last.
const backup = await check('a backup of the whole database', { path: '/v1/backup' }, 200);
if (!backup.type.startsWith('application/vnd.sqlite3') || !backup.text.startsWith('SQLite format 3')) {
  console.log(`FAIL     the backup is not an SQLite file (${backup.type})`);
  failures++;
}
await check('403 a reader asks for a backup', { path: '/v1/backup', token: reader }, 403);
await check('a token revoked', { method: 'DELETE', path: `/v1/tokens/${robot3.id}` }, 204);
await check('a task deleted', { method: 'DELETE', path: other }, 204);

const statuses = [...seen.entries()].sort(([a], [b]) => a - b).map(([s, n]) => `${s}x${n}`).join(' ');
console.log(`${cases} cases, statuses ${statuses}; ${failures} failures`);
process.exit(failures ? 1 : 0);
