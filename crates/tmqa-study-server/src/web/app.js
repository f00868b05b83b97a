// The participant's page (paper section 4.3): consent, device checks, instructions with the
// preloading of every video, training, the test's pairs, the completion code. The server
// decides the stage and checks every step; this page only shows it.
"use strict";

const params = new URLSearchParams(location.search);
const participant = params.get("PROLIFIC_PID") || params.get("participant");
const storageKey = "tmqa-session:" + participant;
let token = localStorage.getItem(storageKey);
let state = null;
const videos = new Map(); // URL -> object URL of the preloaded video
let fullscreenExits = 0;
let running = false; // training or test in progress: leaving full screen pauses it
let resumeWaiters = [];

const $ = (id) => document.getElementById(id);

function show(id) {
  for (const section of document.querySelectorAll("main > section")) section.hidden = section.id !== id;
}

function message(title, text) {
  $("message-title").textContent = title;
  $("message-text").textContent = text;
  show("message");
}

async function api(method, path, body) {
  const headers = { "content-type": "application/json" };
  if (token) headers["x-session"] = token;
  const response = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  let data = {};
  try { data = await response.json(); } catch (e) { /* an empty or non-JSON error body */ }
  return { ok: response.ok, status: response.status, data };
}

function fail(response) {
  message("Something went wrong", response.data.error || "The server answered " + response.status + ".");
  throw new Error(response.data.error || String(response.status));
}

async function begin() {
  if (!participant) {
    message("No participant id", "Open this study from the recruiting site's link, which carries your participant id.");
    return;
  }
  if (token) {
    const response = await api("GET", "/api/state");
    if (response.ok) return route(response.data);
    token = null;
    localStorage.removeItem(storageKey);
  }
  show("consent");
}

$("consent-box").addEventListener("change", () => { $("consent-continue").disabled = !$("consent-box").checked; });

$("consent-continue").addEventListener("click", async () => {
  const response = await api("POST", "/api/session", { participant, consent: true });
  if (response.status === 409) {
    message("You already have a session", "This participant id started the study in another browser. Please continue there, or ask the study's organiser to release your session and reload this page.");
    return;
  }
  if (!response.ok) return fail(response);
  token = response.data.token;
  localStorage.setItem(storageKey, token);
  const stateResponse = await api("GET", "/api/state");
  if (!stateResponse.ok) return fail(stateResponse);
  route(stateResponse.data);
});

function showChecks(checks) {
  const list = $("check-list");
  list.replaceChildren();
  const items = ["a screen of at least " + checks.min_screen_width + " x " + checks.min_screen_height + " pixels"];
  if (checks.require_zoom_100) items.push("the browser's zoom at 100%, so the videos are shown pixel for pixel");
  if (checks.require_fullscreen) items.push("full screen for the whole study");
  for (const text of items) list.appendChild(Object.assign(document.createElement("li"), { textContent: text }));
  show("checks");
}

async function enterFullscreen() {
  if (document.fullscreenElement) return;
  try { await document.documentElement.requestFullscreen(); } catch (e) { /* refused: the check reports it */ }
}

// A video's CSS size that shows it pixel for pixel: with OS scaling (a Retina screen, a
// laptop at 150%) a CSS pixel is several device pixels.
function sizeVideo(video, width, height) {
  video.style.width = width / window.devicePixelRatio + "px";
  video.style.height = height / window.devicePixelRatio + "px";
}

// Lays out a copy of the player, hidden, to measure how large a video and the whole pair come
// out on this screen.
function measurePlayer(width, height) {
  const probe = document.createElement("div");
  probe.style.cssText = "position: fixed; left: 0; top: 0; visibility: hidden; width: max-content;";
  const player = $("player").cloneNode(true);
  player.removeAttribute("id");
  player.hidden = false;
  for (const element of player.querySelectorAll("[id]")) element.removeAttribute("id");
  probe.appendChild(player);
  document.body.appendChild(probe);
  const videos = player.querySelectorAll("video");
  for (const video of videos) sizeVideo(video, width, height);
  const shown = videos[0].getBoundingClientRect();
  const layout = player.getBoundingClientRect();
  probe.remove();
  return { video: shown, layout };
}

async function runChecks() {
  await enterFullscreen();
  // Let the screen settle into full screen before measuring.
  await new Promise((resolve) => setTimeout(resolve, 300));
  const measured = measurePlayer(state.video.width, state.video.height);
  const device = {
    screen_width: screen.width,
    screen_height: screen.height,
    device_pixel_ratio: window.devicePixelRatio,
    window_outer_width: window.outerWidth,
    window_inner_width: window.innerWidth,
    video_css_width: measured.video.width,
    video_css_height: measured.video.height,
    layout_css_width: measured.layout.width,
    layout_css_height: measured.layout.height,
    fullscreen: Boolean(document.fullscreenElement),
    user_agent: navigator.userAgent.slice(0, 400),
  };
  const response = await api("POST", "/api/checks", device);
  if (!response.ok) return fail(response);
  if (!response.data.passed) {
    const list = $("failed-reasons");
    list.replaceChildren();
    for (const reason of response.data.reasons) list.appendChild(Object.assign(document.createElement("li"), { textContent: reason }));
    show("failed");
    return;
  }
  route(response.data.state);
}
$("checks-run").addEventListener("click", runChecks);
$("failed-retry").addEventListener("click", runChecks);

function route(newState) {
  state = newState;
  if (state.stage === "checks") return showChecks(state.checks);
  if (state.stage === "full") return message("The study is full", "Every playlist has its ratings. Thank you for your interest.");
  if (state.stage === "done") return showDone(state.completion_code);
  showInstructions();
}

function showDone(code) {
  running = false;
  $("completion-code").textContent = code;
  show("done");
  if (document.fullscreenElement) document.exitFullscreen().catch(() => {});
}

function remainingPairs() {
  const training = state.training.slice(state.training_seen).map((pair, i) => ({ ...pair, training: state.training_seen + i }));
  const trials = state.trials.slice(state.rated);
  return { training, trials };
}

async function showInstructions() {
  const scale = $("instruction-scale");
  scale.replaceChildren();
  state.labels.forEach((label, i) => scale.appendChild(Object.assign(document.createElement("li"), { textContent: (5 - i) + " " + label })));
  $("training-count").textContent = String(state.training.length);
  $("start").hidden = true;
  show("instructions");
  const { training, trials } = remainingPairs();
  const urls = [...new Set([...training, ...trials].flatMap((pair) => [pair.reference, pair.stimulus]))].filter((url) => !videos.has(url));
  let loaded = 0;
  const progress = () => {
    const fraction = urls.length === 0 ? 1 : loaded / urls.length;
    $("preload").value = fraction;
    $("preload-text").textContent = Math.floor(fraction * 100) + "% (" + loaded + " of " + urls.length + " videos)";
  };
  progress();
  // A few downloads at a time: the progress moves steadily and the server is not flooded.
  const queue = [...urls];
  const worker = async () => {
    while (queue.length) {
      const url = queue.shift();
      const response = await fetch(url, { headers: { "x-session": token } });
      if (!response.ok) throw new Error("video " + url + ": " + response.status);
      videos.set(url, URL.createObjectURL(await response.blob()));
      loaded += 1;
      progress();
    }
  };
  try {
    await Promise.all([worker(), worker(), worker()]);
  } catch (e) {
    return message("The videos could not be loaded", String(e.message) + ". Reload the page to try again.");
  }
  $("start").hidden = false;
}

$("start").addEventListener("click", async () => {
  if (state.checks.require_fullscreen) await enterFullscreen();
  running = true;
  const { training, trials } = remainingPairs();
  for (const pair of training) await trainingPair(pair);
  for (let i = 0; i < trials.length; i++) await testPair(trials[i], state.rated + i);
});

// Leaving full screen pauses the videos until it is restored.
document.addEventListener("fullscreenchange", () => {
  if (!running || !state.checks.require_fullscreen) return;
  if (!document.fullscreenElement) {
    fullscreenExits += 1;
    for (const video of document.querySelectorAll("video")) if (!video.ended) video.pause();
    $("paused").hidden = false;
  } else {
    $("paused").hidden = true;
    // Videos stopped by the pause play on from where they were.
    for (const video of document.querySelectorAll("video")) if (video.paused && !video.ended && video.currentTime > 0) video.play();
    const waiters = resumeWaiters;
    resumeWaiters = [];
    for (const resume of waiters) resume();
  }
});
$("paused-return").addEventListener("click", enterFullscreen);

function whilePaused() {
  return $("paused").hidden ? Promise.resolve() : new Promise((resolve) => resumeWaiters.push(resolve));
}

// Plays both videos together, once, and resolves with how much of each was played, in ms of
// the video's own time (its played ranges: a busy page that delays the events does not
// shorten it).
function playBoth(pair, caption) {
  $("player-caption").textContent = caption;
  const players = [$("video-reference"), $("video-stimulus")];
  const sources = [pair.reference, pair.stimulus];
  for (const video of players) sizeVideo(video, state.video.width, state.video.height);
  show("player");
  return new Promise((resolve) => {
    let ended = 0;
    const playedMs = (video) => {
      let seconds = 0;
      for (let i = 0; i < video.played.length; i++) seconds += video.played.end(i) - video.played.start(i);
      return Math.round(seconds * 1000);
    };
    players.forEach((video, i) => {
      video.onended = () => {
        ended += 1;
        if (ended === 2) resolve(players.map(playedMs));
      };
      video.src = videos.get(sources[i]);
    });
    const startBoth = () => Promise.all(players.map((video) => video.play())).catch(() => {});
    let ready = 0;
    for (const video of players) {
      video.oncanplaythrough = () => {
        video.oncanplaythrough = null;
        ready += 1;
        if (ready === 2) whilePaused().then(startBoth);
      };
    }
  });
}

function scaleButtons(expected) {
  const buttons = $("scale-buttons");
  buttons.replaceChildren();
  return state.labels.map((label, i) => {
    const score = 5 - i;
    const button = Object.assign(document.createElement("button"), { textContent: score + "  " + label });
    button.dataset.score = String(score);
    if (expected !== undefined) {
      button.disabled = true;
      if (score === expected) button.classList.add("expected");
    }
    buttons.appendChild(button);
    return button;
  });
}

async function trainingPair(pair) {
  await whilePaused();
  const caption = "Training pair " + (pair.training + 1) + " of " + state.training.length;
  await playBoth(pair, caption);
  $("scale-caption").textContent = caption;
  scaleButtons(pair.expected);
  $("scale-note").textContent = "The highlighted answer is the expected one for this pair.";
  show("scale");
  await new Promise((resolve) => setTimeout(resolve, state.training_scale_seconds * 1000));
  await whilePaused();
  const response = await api("POST", "/api/training", { pair: pair.training });
  if (!response.ok) return fail(response);
}

async function testPair(trial, position) {
  await whilePaused();
  const caption = "Pair " + (position + 1) + " of " + state.trials.length;
  const started = await api("POST", "/api/trial/start", { trial: trial.trial });
  if (!started.ok) return fail(started);
  const played = await playBoth(trial, caption);
  $("scale-caption").textContent = caption;
  $("scale-note").textContent = "";
  const buttons = scaleButtons(undefined);
  show("scale");
  const score = await new Promise((resolve) => {
    for (const button of buttons) button.addEventListener("click", () => resolve(Number(button.dataset.score)), { once: true });
  });
  for (const button of buttons) button.disabled = true;
  const response = await api("POST", "/api/rating", {
    trial: trial.trial,
    score,
    reference_played_ms: played[0],
    stimulus_played_ms: played[1],
    fullscreen_exits: fullscreenExits,
  });
  if (!response.ok) return fail(response);
  if (response.data.completion_code) showDone(response.data.completion_code);
}

begin();
