// clients/ts/src/a3p.ts compiled, used against a daemon (through the validating proxy): every
// method answers, and a refusal is a ProblemError carrying the problem.
//
//   node ts_client.mjs COMPILED_A3P_JS BASE_URL TOKEN
import assert from 'node:assert/strict';

const [module, base, token] = process.argv.slice(2);
const { A3pClient, ProblemError, figuresOf } = await import(module);
const c = new A3pClient(base, token);

const ack = await c.report('ts', 'door', [{ state: 'OPEN', approach: 'auto', duration: 4.2 }, { state: 'OPEN', approach: 'tele', duration: 9.1 }]);
assert.equal(ack.accepted, 2);
const d = await c.decision('ts', 'door', { state: 'OPEN', risk: 0.1 });
assert.equal(d.approach, 'auto');
assert.ok(figuresOf(d).expected_time > 0);
assert.equal((await c.table('ts', 'door')).outcomes, 2);
assert.deepEqual((await c.policy('ts', 'door', { risk: 1 })).policy, { OPEN: 'auto' });
assert.equal((await c.riskCurve('ts', 'door', { steps: 3 })).points.length, 3);
assert.equal((await c.history('ts', 'door')).outcomes, 2);
assert.ok((await c.summary({ limit: 10 })).tasks >= 1);
assert.ok((await c.robots()).robots.some((r) => r.robot === 'ts'));
await assert.rejects(c.table('ts', 'nothing'), (e) => e instanceof ProblemError && e.status === 404 && e.problem.code === 'not_found');
console.log('ts client: 9 calls answered, a 404 as ProblemError');
