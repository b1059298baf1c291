// Validates a3pd's responses against the OpenAPI document and its JSON Schemas (2020-12).
//
//   node validate.mjs --check-spec            every operation's schemas exist and compile
//   node validate.mjs CAPTURE.jsonl           each line {method, path, status, type, body}:
//                                             the body must validate against the schema the
//                                             OpenAPI document gives that route and status
// Exit status 0 when everything validates, 1 otherwise (each failure printed).
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import Ajv2020 from 'ajv/dist/2020.js';
import addFormats from 'ajv-formats';
import YAML from 'yaml';

const here = path.dirname(fileURLToPath(import.meta.url));
const schemaDir = path.resolve(here, '../../schemas');
const base = 'https://a3p.dev/schemas/';

const ajv = new Ajv2020({ strict: true, allErrors: true, strictRequired: false, allowUnionTypes: true });
addFormats(ajv);
for (const f of fs.readdirSync(schemaDir).filter((f) => f.endsWith('.json'))) {
  // Keyed by a base URI so that the files' relative references resolve as they do on disk.
  ajv.addSchema(JSON.parse(fs.readFileSync(path.join(schemaDir, f), 'utf8')), base + f);
}
const api = YAML.parse(fs.readFileSync(path.join(schemaDir, 'openapi.yaml'), 'utf8'));

const failures = [];
const fail = (msg) => failures.push(msg);

// Route templates -> regexes.
const routes = Object.entries(api.paths).map(([template, item]) => ({
  template,
  item,
  re: new RegExp('^' + template.replace(/\{[^}]+\}/g, '[^/]+') + '$'),
}));

function schemaFor(ref) {
  const id = ref.startsWith('http') ? ref : base + ref;
  const v = ajv.getSchema(id);
  if (!v) fail(`schema ${ref} is referenced but not found`);
  return v;
}

function responseSchema(op, status, type) {
  const r = op.responses[String(status)] ?? op.responses[`${String(status)[0]}XX`];
  if (!r) return { error: `status ${status} is not documented` };
  const resolved = r.$ref ? api.components.responses[r.$ref.split('/').pop()] : r;
  if (!resolved.content) return { none: true };
  const media = Object.keys(resolved.content).find((m) => type.startsWith(m));
  if (!media) return { error: `content type ${type} is not documented for ${status}` };
  const s = resolved.content[media].schema;
  if (!s.$ref) return { none: true };
  return { validate: schemaFor(s.$ref), name: s.$ref };
}

if (process.argv[2] === '--check-spec') {
  for (const { template, item } of routes) {
    for (const [method, op] of Object.entries(item)) {
      if (method === 'parameters') continue;
      if (!op.responses || Object.keys(op.responses).length === 0) fail(`${method} ${template}: no responses`);
      const body = op.requestBody?.content;
      if (['post', 'put'].includes(method) && !body) fail(`${method} ${template}: no request body schema`);
      for (const m of Object.values(body ?? {})) if (m.schema?.$ref) schemaFor(m.schema.$ref);
      for (const [code, r] of Object.entries(op.responses)) {
        const resolved = r.$ref ? api.components.responses[r.$ref.split('/').pop()] : r;
        for (const m of Object.values(resolved?.content ?? {})) if (m.schema?.$ref) schemaFor(m.schema.$ref);
        if (code === '200' && method !== 'delete' && !resolved.content) fail(`${method} ${template}: 200 without content`);
      }
    }
  }
  console.log(`checked ${routes.length} paths`);
} else {
  const lines = fs.readFileSync(process.argv[2], 'utf8').split('\n').filter(Boolean);
  let checked = 0;
  for (const line of lines) {
    const c = JSON.parse(line);
    const route = routes.find((r) => r.re.test(c.path));
    if (!route) {
      // An unknown path must be refused with a problem.
      if (c.status !== 404) fail(`${c.method} ${c.path}: no such route, yet answered ${c.status}`);
      const v = ajv.getSchema(base + 'problem.json');
      if (!v(JSON.parse(c.body))) fail(`${c.method} ${c.path} 404: ${ajv.errorsText(v.errors)}`);
      ++checked;
      continue;
    }
    const op = route.item[c.method.toLowerCase()];
    if (!op) {
      if (c.status === 405) {  // a method the route does not have, refused as it should be
        const v = ajv.getSchema(base + 'problem.json');
        if (!v(JSON.parse(c.body))) fail(`${c.method} ${c.path} 405: ${ajv.errorsText(v.errors)}`);
        ++checked;
        continue;
      }
      fail(`${c.method} ${route.template}: not in openapi.yaml`);
      continue;
    }
    const s = responseSchema(op, c.status, c.type);
    if (s.error) { fail(`${c.method} ${route.template}: ${s.error}`); continue; }
    if (s.none) continue;
    let body;
    try { body = JSON.parse(c.body); } catch { fail(`${c.method} ${c.path} ${c.status}: body is not JSON`); continue; }
    if (!s.validate(body)) {
      fail(`${c.method} ${c.path} ${c.status} against ${s.name}: ${ajv.errorsText(s.validate.errors)}\n  body: ${c.body.slice(0, 300)}`);
    }
    ++checked;
  }
  console.log(`validated ${checked} responses of ${lines.length} captured`);
}
for (const f of failures) console.error('FAIL ' + f);
process.exit(failures.length ? 1 : 0);
