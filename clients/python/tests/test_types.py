"""a3p.types says what schemas/ says: each TypedDict has exactly the properties of the schema it
stands for, with matching types, all the way down (nested objects, arrays, maps). The schemas
are the daemon's own (GET /v1/openapi.json, bundled from schemas/ at build), so a field added to
or removed from the API without its Python type fails here."""
from __future__ import annotations

import json
import sys
import typing
import urllib.request

import pytest

from a3p import types

# Each root TypedDict and the component it stands for.
ROOTS = {
    "Outcome": "Outcome",
    "IngestResult": "IngestResult",
    "Decision": "Decision",
    "ExploreAnswer": "Explore",
    "Policy": "Policy",
    "RiskCurve": "RiskCurve",
    "Table": "Table",
    "History": "History",
    "TaskDefinition": "TaskDefinition",
    "Task": "Task",
    "TaskList": "TaskList",
    "Robots": "Robots",
    "Summary": "Summary",
    "Fleet": "Fleet",
    "ImportResult": "ImportResult",
    "Token": "Token",
    "TokenList": "TokenList",
}

PRIMITIVES = {str: {"string"}, int: {"integer"}, float: {"number", "integer"}, bool: {"boolean"}}


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    sys.path.insert(0, __file__.rsplit("/", 1)[0])
    from conftest import Daemon  # the same daemon as every test's

    d = Daemon(str(tmp_path_factory.mktemp("types") / "a3p.db"))
    try:
        with urllib.request.urlopen(d.url + "/v1/openapi.json", timeout=10) as r:
            yield json.load(r)
    finally:
        d.stop()


class Checker:
    def __init__(self, api):
        self.api = api
        self.problems = []

    def resolve(self, s):
        while "$ref" in s:
            node = self.api
            for part in s["$ref"][2:].split("/"):
                node = node[part]
            s = {**node, **{k: v for k, v in s.items() if k != "$ref"}}
        if "allOf" in s:
            merged = {k: v for k, v in s.items() if k != "allOf"}
            props = dict(merged.get("properties", {}))
            for part in s["allOf"]:
                part = self.resolve(part)
                props.update(part.get("properties", {}))
                for k in ("type", "additionalProperties"):
                    if k in part and k not in merged:
                        merged[k] = part[k]
            merged["properties"] = props
            s = merged
        return s

    def types_of(self, s):
        s = self.resolve(s)
        if "type" in s:
            t = s["type"]
            return set(t) if isinstance(t, list) else {t}
        if "properties" in s:
            return {"object"}
        if "enum" in s:
            return {{str: "string", bool: "boolean", int: "integer", float: "number"}[type(v)]
                    for v in s["enum"] if v is not None}
        for key in ("oneOf", "anyOf"):
            if key in s:
                out = set()
                for alt in s[key]:
                    out |= self.types_of(alt)
                return out
        if "const" in s:
            c = s["const"]
            return {"boolean" if isinstance(c, bool) else "string" if isinstance(c, str)
                    else "integer" if isinstance(c, int) else "number"}
        return set()

    def alternatives(self, s):
        """The schema's alternatives (oneOf, anyOf), resolved; [s] when it has none."""
        s = self.resolve(s)
        for key in ("oneOf", "anyOf"):
            if key in s:
                out = []
                for alt in s[key]:
                    out += self.alternatives(alt)
                return out
        return [s]

    def properties(self, s):
        """Every property an object of schema s may have, over its alternatives."""
        props = {}
        for alt in self.alternatives(s):
            props.update(alt.get("properties", {}))
        return props

    def check(self, py, schema, where):
        schema = self.resolve(schema)
        origin = typing.get_origin(py)
        kinds = self.types_of(schema) - {"null"}
        if origin is typing.Union:
            args = [a for a in typing.get_args(py) if a is not type(None)]
            if len(args) != 1 or "null" not in self.types_of(schema):
                self.problems.append(f"{where}: Python {py!r}, schema {sorted(self.types_of(schema))}")
                return
            alts = [a for a in self.alternatives(schema) if self.types_of(a) != {"null"}]
            self.check(args[0], alts[0] if len(alts) == 1 else schema, where)
            return
        if py in PRIMITIVES:
            if not kinds or not kinds <= PRIMITIVES[py] | ({"integer"} if py is float else set()):
                self.problems.append(f"{where}: Python {py.__name__}, schema {sorted(kinds)}")
        elif typing.is_typeddict(py):
            self.object(py, schema, where)
        elif origin in (list, typing.List):
            if kinds != {"array"}:
                self.problems.append(f"{where}: Python list, schema {sorted(kinds)}")
            else:
                self.check(typing.get_args(py)[0], schema.get("items", {}), where + "[]")
        elif origin in (dict, typing.Dict):
            if kinds != {"object"}:
                self.problems.append(f"{where}: Python dict, schema {sorted(kinds)}")
            elif self.properties(schema):
                self.problems.append(f"{where}: Python dict, but the schema names its properties "
                                     f"{sorted(self.properties(schema))}: a TypedDict")
            else:
                extra = schema.get("additionalProperties", {})
                self.check(typing.get_args(py)[1], extra if isinstance(extra, dict) else {},
                           where + "{}")
        elif py is object:
            pass  # anything
        else:
            self.problems.append(f"{where}: Python {py!r} is not a type this check knows")

    def object(self, td, schema, where):
        props = self.properties(schema)
        hints = typing.get_type_hints(td)
        for missing in sorted(set(props) - set(hints)):
            self.problems.append(f"{where}.{missing}: in the schema, not in {td.__name__}")
        for extra in sorted(set(hints) - set(props)):
            self.problems.append(f"{where}.{extra}: in {td.__name__}, not in the schema")
        for name in sorted(set(props) & set(hints)):
            self.check(hints[name], props[name], f"{where}.{name}")


def test_every_typed_dict_has_its_schema_s_properties_and_types(api):
    c = Checker(api)
    for name, component in ROOTS.items():
        if not hasattr(types, name):
            c.problems.append(f"{name}: no such TypedDict in a3p.types")
            continue
        c.check(getattr(types, name), {"$ref": f"#/components/schemas/{component}"}, name)
    assert not c.problems, "a3p/types.py differs from schemas/:\n  " + "\n  ".join(c.problems)


def test_every_answer_schema_has_a_typed_dict(api):
    covered = set(ROOTS.values())
    answers = set()
    for item in api["paths"].values():
        for op in item.values():
            if not isinstance(op, dict):
                continue
            for code, resp in op.get("responses", {}).items():
                if not code.startswith("2"):
                    continue
                for media in resp.get("content", {}).values():
                    ref = media.get("schema", {}).get("$ref", "")
                    if ref.startswith("#/components/schemas/"):
                        answers.add(ref.rsplit("/", 1)[1])
    assert answers - covered - {"Health"} == set(), "answers without a TypedDict"
