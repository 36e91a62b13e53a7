// The agents the page can watch, race and evaluate, kept in the run store's `agents`: the one
// training here, the pretrained ones of the manifest (agents/index.json), the last one trained here
// and uploaded files. A pretrained agent's file is fetched the first time it drives, then kept.
import { CURRENT_AGENT, METHODS } from "./state.js";

/** The name `racePicks` gives the person driving. */
export const YOU = "you";
const PRETRAINED = "pretrained-";
const PRETICKED = 3;

/** One line on an agent file's summary (the facade's agentInfo), as the page shows it. */
export function describeAgent(info, source) {
  const m = info.summary?.evaluation;
  const metrics = m ? ` · on unseen tracks: ${m.avg_length.toFixed(0)} ticks, ${m.avg_speed.toFixed(1)} m/s, gym score ${m.avg_gym_score.toFixed(0)}` : "";
  const cap = info.speed_cap == null ? "no speed cap" : `trained with speed cap ${info.speed_cap} m/s`;
  return `${source}: ${METHODS[info.method]?.label ?? info.method}, ` +
    `${info.members} member${info.members === 1 ? "" : "s"}, ${info.summary.episodes} episodes, ${cap}${metrics}`;
}

/**
 * The agent list of `run`, with pretrained agents from the folder `agentsBase` (a URL, or null for
 * none). Returns { add, loadManifest, json, seat, raceCars }.
 */
export function agentList(run, agentsBase) {
  const files = new Map(); // name → the fetched agent file

  /** Adds agent `name` to the list, or updates it. */
  function add(name, agent) {
    const agents = new Map(run.get().agents);
    agents.set(name, { ...agents.get(name), ...agent });
    run.set({ agents });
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
        const metrics = entry.metrics
          ? ` · ${Math.round(entry.metrics.avg_length)} ticks, gym score ${Math.round(entry.metrics.avg_gym_score)}` : "";
        const name = `pretrained ${entry.label ?? METHODS[entry.method]?.label ?? entry.method}`;
        // `key` tells apart two agents of one method (default: the method).
        agents.set(`${PRETRAINED}${entry.key ?? entry.method}`, {
          label: `${name}${metrics}`, name, file: entry.file, source: "pretrained", method: entry.method,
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

  return { add, loadManifest, json, seat, raceCars };
}
