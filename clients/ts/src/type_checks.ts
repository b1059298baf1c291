// Compile-time checks that the generated types bind: each @ts-expect-error must find an error,
// or tsc fails ("unused directive") — so loose types (any) would be caught.
import { A3pClient, figuresOf } from "./a3p";

export async function checks(c: A3pClient): Promise<number> {
  const d = await c.decision("pr2", "corridor", { state: "START", risk: 0.5 });
  // @ts-expect-error the risk is a number
  await c.decision("pr2", "corridor", { state: "START", risk: "low" });
  // @ts-expect-error the state is required
  await c.decision("pr2", "corridor", { risk: 0.5 });
  // @ts-expect-error an untried decision has no figures: they must be asked for
  void d.expected_time.toFixed();
  const f = figuresOf(d);
  const table = await c.table("pr2", "corridor");
  // @ts-expect-error a table has no such field
  void table.nonsense;
  // @ts-expect-error an outcome needs a duration
  await c.report("pr2", "corridor", [{ state: "START" }]);
  return (f?.expected_time ?? 0) + table.entries;
}
