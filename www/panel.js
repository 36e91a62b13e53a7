// The controls: the primary actions, the agent menu and the grass rule under the track, the
// on-screen driving pad, and the panel of settings beside it. Every control reads and writes the
// stores (settings and run) and never another control; each button calls one of the
// playground's actions; what a control shows (enabled, ticked, its text) follows the stores.
import { YOU } from "./agents.js";
import { button, choiceField, el, formulas, numberField, optionalSlider, touchPad } from "./controls.js";
import { METHODS, randomSeed, trainConfig } from "./state.js";

/** The configuration a trainer would be built with now, without the stages it can change while it runs. */
function structuralPart(cfg) {
  const { stages, ...rest } = cfg;
  return rest;
}

/**
 * The primary actions, the agent menu and the grass rule, into `slot` (under the track, so that
 * they are on screen with it); returns { grass, agentPick }.
 */
function primaryActions(slot, { settings, run, actions, tracks }) {
  // The one grass rule: the agents' labels, Watch, Race and Evaluate all follow it.
  const grass = el("input", { type: "checkbox", id: "er-grass", "data-key": "grassEnds",
    title: "On: a car that reaches the grass ends its run, as the paper trains and evaluates. Off: it drives on, as gym scores it. The agents' numbers, Watch, Race and Evaluate all follow this." });
  grass.checked = settings.get().grassEnds;
  grass.addEventListener("change", () => settings.set({ grassEnds: grass.checked }));

  const agentPick = el("select", { "data-key": "agent", id: "er-agent", title: "The agent Watch drives and Evaluate tests." });
  agentPick.addEventListener("change", () => run.set({ agent: agentPick.value }));
  slot.append(
    el("div", { class: "buttons" },
      button("play", "Train", "Start or continue training in the worker; press again to pause (the agent is kept).",
        actions.play).node,
      button("watch", "Watch", "Watch the chosen agent drive a track without exploration noise.", () => actions.race("watch")).node,
      button("race", "Race", `Race the ticked cars (up to ${run.get().library.raceCars}) on one track.`, () => actions.race("race")).node,
      button("drive", "Drive yourself", "Drive with the arrow keys or WASD, or the on-screen pad; R restarts.", () => actions.race("drive")).node,
      button("stop", "Stop", "Stop watching, racing or driving.", actions.stop).node,
      button("evaluate", "Evaluate", `Test the chosen agent on the development ${tracks} without exploration noise, under the grass rule beside the agent menu.`, actions.evaluate).node),
    el("div", { class: "er-actions-row" },
      el("div", { class: "field er-agent-field" }, el("label", { for: agentPick.id, text: "Agent" }), agentPick,
        el("div", { class: "field inline" }, grass, el("label", { for: grass.id, text: "a car on the grass ends its run (the paper's rule; off: gym's)" })))));
  return { grass, agentPick };
}

/** The race list and the Save and Load buttons: { raceList, saveButtons }. */
function raceAndSave(run, actions) {
  const upload = el("input", { type: "file", accept: ".json,application/json", "data-action": "upload", id: "er-upload",
    title: "Load an agent file saved by this page or by racer train." });
  upload.addEventListener("change", async () => {
    const file = upload.files[0];
    if (!file) return;
    const text = await file.text();
    upload.value = "";
    actions.upload(text, file.name);
  });
  const raceList = el("div", { class: "race-list", "data-race": "" });
  raceList.addEventListener("change", (event) => {
    const { value, checked } = event.target;
    const picks = run.get().racePicks.filter((name) => name !== value);
    run.set({ racePicks: checked ? picks.concat([value]) : picks });
  });
  const saveButtons = el("div", { class: "buttons" },
    button("save", "Save agent", "Download the agent being trained as JSON.", actions.save).node,
    el("label", { for: upload.id, class: "file-label", text: "Load agent…" }), upload);
  return { raceList, saveButtons };
}

/**
 * The agent menu `agentPick`: the agents to pick from, in the list's order (options are only ever
 * added, in their place, or renamed), and the one picked.
 */
function showAgents(agentPick, { agents, agent }) {
  let previous = null;
  for (const [name, a] of agents) {
    let option = [...agentPick.options].find((o) => o.value === name);
    if (!option) {
      option = el("option", { value: name });
      if (previous) previous.after(option);
      else agentPick.prepend(option);
    }
    option.textContent = a.label;
    if (a.title) option.title = a.title;
    previous = option;
  }
  agentPick.value = agent;
}

/** The race list, rebuilt when the agents change: one box per agent and one for the person. */
function listRaceCars(raceList, { agents, racePicks }, run) {
  raceList.replaceChildren();
  const box = (value, text) => {
    const cb = el("input", { type: "checkbox", value, id: `er-race-${value}` });
    cb.checked = racePicks.includes(value);
    raceList.append(el("div", { class: "field inline" }, cb, el("label", { for: cb.id, text })));
  };
  for (const [name, a] of agents) box(name, a.label);
  box(YOU, "you (arrow keys / WASD / on-screen pad)");
  limitRacePicks(raceList, racePicks, run);
}

/** With as many cars ticked as a race takes, the other boxes cannot be ticked. */
function limitRacePicks(raceList, racePicks, run) {
  const full = racePicks.length >= run.get().library.raceCars;
  for (const cb of raceList.querySelectorAll("input")) cb.disabled = full && !cb.checked;
}

/**
 * The method's text, the reward formulas with their numbers, and which reward's editor shows,
 * for settings `state`.
 */
function showMethodText(root, state, { run, presets, methodText, rewardF1, rewardF2, rewardProgress }) {
  const $ = (sel) => root.querySelector(sel);
  methodText.textContent = METHODS[state.method].text;
  const f = formulas(state);
  rewardF1.textContent = f.f1;
  rewardF2.textContent = f.f2;
  rewardProgress.textContent = f.progress;
  const unused = run.get().library.unused[state.method];
  for (const input of root.querySelectorAll(".er-panel [data-key]")) {
    input.closest(".field").hidden = unused.includes(input.dataset.key);
  }
  const progressReward = presets[state.method].stages.stage1_reward === "Progress";
  $("[data-reward=progress]").hidden = !progressReward;
  $("[data-reward=paper]").hidden = progressReward;
}

/**
 * Builds the controls into `root`'s slots. `actions`: { play (train or pause), race(kind), stop,
 * evaluate, step, reset, restoreDefaults, save, upload(json, name) }; `driving`: the driverInput
 * the pad feeds; `signal` ends the pad's listeners. No button is ever `disabled` (that would drop
 * the keyboard's focus when it is pressed): one that cannot act now is `aria-disabled` and
 * ignores presses.
 */
export function buildPanel(root, { settings, run, presets, actions, driving, signal }) {
  const $ = (sel) => root.querySelector(sel);
  const tracks = run.get().library.testTracks.label;
  $("[data-out=test-tracks]").textContent = tracks;
  const section = (title, ...children) => el("fieldset", {}, el("legend", { text: title }), ...children);
  const field = (key, opts) => numberField(settings, key, opts);
  const compact = (...keys) => keys.map((k) => field(k, { compact: true }));
  const methodText = el("p", { class: "teach", "data-out": "method-text" });
  const note = el("p", { class: "note", "data-out": "reset-note", hidden: "" });
  const capWarning = el("p", { class: "note", "data-out": "cap-warning", hidden: "" });
  const agentInfo = el("p", { class: "muted", "data-out": "agent-info" });

  const { grass, agentPick } = primaryActions($("[data-slot=actions]"), { settings, run, actions, tracks });

  const training = el("div", { class: "buttons" },
    button("step", "Step one episode", "Train exactly one more episode, then pause.", actions.step).node,
    button("reset", "Reset", "Forget the agent being trained; the next Train starts afresh with the current settings.", actions.reset).node,
    button("defaults", "Restore defaults", "Every setting back to the page's defaults (the laps recipe, track 0).", actions.restoreDefaults).node);

  const rewardF1 = el("p", { class: "formula", "data-out": "f1" });
  const rewardF2 = el("p", { class: "formula", "data-out": "f2" });
  const rewardProgress = el("p", { class: "formula", "data-out": "progress" });
  const showMethod = (state) => showMethodText(root, state, { run, presets, methodText, rewardF1, rewardF2, rewardProgress });
  const seedRow = el("div", { class: "row" }, field("seed", { compact: true }),
    button("random-track", "Random track", "A new random track seed.", () => settings.set({ seed: randomSeed() })).node);

  const { raceList, saveButtons } = raceAndSave(run, actions);

  $("[data-slot=panel]").append(
    section("Method", choiceField(settings, "method"), methodText,
      el("details", {}, el("summary", { text: "Method options" }),
        choiceField(settings, "backbone"), choiceField(settings, "weights"), choiceField(settings, "features"),
        field("members"), field("episodes"), field("trainSeed"))),
    section("Training", el("div", { class: "er-cap" }, optionalSlider(settings, "speedCap"), capWarning), training, note,
      field("moreEpisodes", { compact: true }),
      choiceField(settings, "sim"), field("drawEvery")),
    section("Watch, race, drive", agentInfo,
      seedRow, choiceField(settings, "camera"),
      el("p", { class: "muted", text: `Race these (up to ${run.get().library.raceCars}):` }), raceList, saveButtons),
    section("Stage rewards",
      el("div", { "data-reward": "progress" },
        el("p", { class: "teach", text: "The laps recipe pays for progress along the track. Edits reach the worker on the next tick." }),
        rewardProgress,
        el("div", { class: "grid4" }, ...compact("progressLap", "progressTiles", "progressTick", "progressCrash"))),
      el("div", { "data-reward": "paper" },
        el("p", { class: "teach", text: "Stage 1 pays f1, stage 2 (from the switch episode) pays f2. ψ is the car's heading (radians); right and left are the distances to the road's edges (m). Edits reach the worker on the next tick." }),
        rewardF1,
        el("div", { class: "grid4" }, ...compact("f1Speed", "f1Angle", "f1Margin", "f1Grass")),
        rewardF2,
        el("div", { class: "grid4" }, ...compact("f2A", "f2B", "f2C", "f2Grass")),
        el("div", { class: "grid2" }, ...compact("stageSwitch", "stage2SpeedCap")))),
    el("details", { class: "advanced" }, el("summary", { text: "Advanced: learning rates, τ, γ, batch, noise" }),
      el("div", { class: "grid2" }, ...compact("actorLr", "criticLr", "tau", "gamma", "batch", "sigma", "theta", "crashReplay"))));

  const touch = $("[data-slot=touch]");
  touch.append(touchPad(driving, { signal }));

  /** Which actions can be pressed now, Train's words, the pad, and whether the settings still fit the run. */
  function showButtons() {
    const { running, trainerConfig, finished, raceHasHuman, evaluating } = run.get();
    const b = (name) => root.querySelector(`[data-action=${name}]`);
    const more = settings.get().moreEpisodes;
    // One toggle: pressed while training. Its words name what pressing it starts and stay put
    // while it is pressed (a toggle's name should not change with its state); the glyph shows
    // that pressing it again pauses.
    const trains = running === "train";
    const play = b("play");
    play.setAttribute("aria-pressed", String(trains));
    play.title = trains ? "Training: press to pause (the agent is kept)." : "Start or continue training in the worker.";
    const words = trains || !trainerConfig ? "Train"
      : finished ? `Train ${more} more episode${more === 1 ? "" : "s"}` : "Continue training";
    play.replaceChildren(el("span", { class: "glyph", "aria-hidden": "true", text: trains ? "❚❚" : "▶" }), ` ${words}`);
    // The on-screen pad while a person drives (alone or in a race).
    touch.hidden = !(running === "drive" || (running === "race" && raceHasHuman));
    const inactive = (name, yes) => b(name).setAttribute("aria-disabled", String(yes));
    inactive("stop", !["watch", "race", "drive"].includes(running));
    inactive("save", !trainerConfig);
    inactive("evaluate", Boolean(evaluating));
    root.dataset.running = running;
    const stale = trainerConfig &&
      JSON.stringify(structuralPart(trainerConfig)) !== JSON.stringify(structuralPart(trainConfig(settings.get(), presets)));
    note.hidden = !stale;
    note.textContent = "Settings changed: press Reset, then Train, to train with them.";
  }

  settings.subscribe((state, changed) => {
    if (changed.includes("grassEnds")) grass.checked = state.grassEnds;
    showMethod(state);
    showButtons();
  });
  run.subscribe((state, changed) => {
    const has = (...keys) => keys.some((k) => changed.includes(k));
    if (has("running", "trainerConfig", "finished", "raceHasHuman", "evaluating")) showButtons();
    if (has("agents", "agent")) showAgents(agentPick, state);
    if (has("agents")) listRaceCars(raceList, state, run);
    else if (has("racePicks")) {
      for (const cb of raceList.querySelectorAll("input")) cb.checked = state.racePicks.includes(cb.value);
      limitRacePicks(raceList, state.racePicks, run);
    }
    if (has("capWarning")) {
      capWarning.textContent = state.capWarning;
      capWarning.hidden = !state.capWarning;
    }
    if (has("agentInfo")) agentInfo.textContent = state.agentInfo;
  });
  showMethod(settings.get());
  showButtons();
  showAgents(agentPick, run.get());
  listRaceCars(raceList, run.get(), run);
}
