// The agents the page can watch, race and evaluate, kept in the run store's `agents`: the one
// training here, the pretrained ones of the manifest (agents/index.json), the last one trained here
// and uploaded files. A pretrained agent's file is fetched the first time it drives, then kept:
// its entry's `watch` file (the actor only, in the compact layout: all that watching, racing and
// evaluating read) when the manifest names one, else its full `file`.
import { grassRule } from "./layout.js";
import { CURRENT_AGENT, METHODS, own } from "./state.js";

/** The name `racePicks` gives the person driving. */
export const YOU = "you";
const PRETRAINED = "pretrained-";
const PRETICKED = 3;

/** One line on an agent file's summary (the facade's agentInfo), as the page shows it. */
export function describeAgent(info, source) {
  const m = info.summary?.evaluation;
  const metrics = m ? ` · on unseen tracks: ${m.avg_length.toFixed(0)} ticks, ${m.avg_speed.toFixed(1)} m/s, gym score ${m.avg_gym_score.toFixed(0)}` : "";
  const cap = info.speed_cap == null ? "no speed cap" : `trained with speed cap ${info.speed_cap} m/s`;
  return `${source}: ${own(METHODS, info.method)?.label ?? info.method}, ` +
    `${info.members} member${info.members === 1 ? "" : "s"}, ${info.summary.episodes} episodes, ${cap}${metrics}`;
}

/** A manifest entry's evaluation under the grass rule `grassEnds`, or undefined. */
function evaluationUnder(entry, grassEnds) {
  return entry.evaluations?.find((e) => e.grass_terminates === grassEnds);
}

/**
 * A pretrained agent's menu label and its title: its numbers on the development tracks under the grass
 * rule in force, from the manifest, which carries one evaluation per rule with its command.
 */
function pretrainedLabel(name, entry, grassEnds) {
  const e = evaluationUnder(entry, grassEnds);
  if (!e) return { label: name, title: `No evaluation under the rule "${grassRule(grassEnds)}" in the manifest.` };
  const m = e.metrics;
  return {
    label: `${name} · ${Math.round(m.avg_length)} ticks, gym score ${Math.round(m.avg_gym_score)}, ` +
      `${Math.round(100 * m.laps_completed)} % laps`,
    title: `Its mean over tracks ${e.seed_start}–${e.seed_start + e.episodes - 1}, ${grassRule(grassEnds)}: episode ` +
      "length in ticks (50 ticks = 1 s, 1000 at most), gym score (1000 per lap − 0.1 per tick) and the share " +
      `of laps finished. Reproduce: ${e.command}`,
  };
}

/**
 * The agent list of `run`, with pretrained agents from the folder `agentsBase` (a URL, or null for
 * none); their labels follow the grass rule `grassEnds()` returns. Returns { add, loadManifest,
 * relabel, pretrained, keyOf, json, seat, raceCars }.
 */
export function agentList(run, agentsBase, grassEnds) {
  const files = new Map(); // name → the fetched agent file

  /**
   * Adds agent `name` to the list, or updates it. A new agent with an `order` (a number) goes
   * before the first listed agent of a higher order, so such agents keep their order whenever
   * each is added; the others go last.
   */
  function add(name, agent) {
    const listed = run.get().agents;
    if (listed.has(name) || !Number.isFinite(agent.order)) {
      const agents = new Map(listed);
      agents.set(name, { ...agents.get(name), ...agent });
      run.set({ agents });
      return;
    }
    const entries = [...listed];
    const at = entries.findIndex(([, a]) => Number.isFinite(a.order) && a.order > agent.order);
    entries.splice(at < 0 ? entries.length : at, 0, [name, agent]);
    run.set({ agents: new Map(entries) });
  }

  /**
   * Lists the manifest's agents (all at once) and ticks the first three for a race; resolves to
   * the manifest's entries ([] when there is none or it cannot be read, which the error box says).
   */
  async function loadManifest() {
    if (!agentsBase) return [];
    try {
      const response = await fetch(new URL("index.json", agentsBase));
      if (!response.ok) return [];
      const manifest = await response.json();
      const entries = manifest.agents ?? [];
      const agents = new Map(run.get().agents);
      for (const entry of entries) {
        const name = `pretrained ${entry.label ?? own(METHODS, entry.method)?.label ?? entry.method}`;
        // `key` tells apart two agents of one method (default: the method).
        agents.set(`${PRETRAINED}${entry.key ?? entry.method}`, {
          ...pretrainedLabel(name, entry, grassEnds()), name, entry, file: entry.watch ?? entry.file, source: "pretrained", method: entry.method,
        });
      }
      const pretrained = [...agents.keys()].filter((k) => k.startsWith(PRETRAINED)).slice(0, PRETICKED);
      run.set({ agents, racePicks: [...new Set(run.get().racePicks.concat(pretrained))] });
      return entries;
    } catch (err) {
      run.set({ error: `Could not read the pretrained agents: ${err.message}` });
      return [];
    }
  }

  /**
   * The name (in `agents`) of the pretrained agent with manifest key `key`, or else of method
   * `method`'s own (the entry keyed by the method, else its first); null when there is none.
   */
  function pretrained(method, key = "") {
    const agents = run.get().agents;
    if (key) return agents.has(`${PRETRAINED}${key}`) ? `${PRETRAINED}${key}` : null;
    if (agents.has(`${PRETRAINED}${method}`)) return `${PRETRAINED}${method}`;
    return [...agents].find(([name, a]) => name.startsWith(PRETRAINED) && a.method === method)?.[0] ?? null;
  }

  /** The manifest key of pretrained agent `name`, or "" for any other agent. */
  function keyOf(name) {
    return name.startsWith(PRETRAINED) ? name.slice(PRETRAINED.length) : "";
  }

  /** The pretrained agents' labels under the grass rule now in force. */
  function relabel() {
    const agents = new Map(run.get().agents);
    for (const [key, a] of agents) {
      if (a.entry) agents.set(key, { ...a, ...pretrainedLabel(a.name, a.entry, grassEnds()) });
    }
    run.set({ agents });
  }

  /** Agent `name`'s file (JSON text), fetched once. */
  async function json(name) {
    const agent = run.get().agents.get(name);
    if (!agent) throw new Error(`no agent named ${name}`);
    if (agent.json) return agent.json;
    if (!files.has(name)) {
      const response = await fetch(new URL(agent.file, agentsBase));
      if (!response.ok) throw new Error(`${agent.file}: HTTP ${response.status}`);
      files.set(name, await response.text());
    }
    return files.get(name);
  }

  /** The RACE command's car for agent `name`. */
  async function seat(name) {
    if (name === CURRENT_AGENT) return { kind: "trainer", name: "training live", method: run.get().trainerConfig?.method };
    const agent = run.get().agents.get(name);
    return { kind: "agent", json: await json(name), name: agent.name ?? agent.label, source: agent.source,
      method: agent.method ?? agent.info?.method };
  }

  /** The cars ticked for a race, in the order they are listed (the person last). */
  async function raceCars() {
    const { agents, racePicks, library } = run.get();
    const picks = [...agents.keys(), YOU].filter((name) => racePicks.includes(name));
    if (picks.length > library.raceCars) throw new Error(`A race has at most ${library.raceCars} cars: untick some.`);
    const cars = [];
    for (const pick of picks) cars.push(pick === YOU ? { kind: "human", name: "you" } : await seat(pick));
    return cars;
  }

  return { add, loadManifest, relabel, pretrained, keyOf, json, seat, raceCars };
}
