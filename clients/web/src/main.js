// The urmotion dashboard: live plots (uPlot), a 3D arm (three.js), move forms and Stop.
// It subscribes to the robot's Server-Sent Events; it never polls.
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import "./style.css";

const WINDOW_S = 10; // seconds of history in the plots
const RATE = 25; // samples per second from the stream
const COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b"];
const $ = (id) => document.getElementById(id);

const ui = { robot: null, robots: [], source: null, plots: [], buffers: null, dirty: false, last: null, periods: [] };
window.dashboard = ui; // for the browser tests and the curious

// ---------- messages ----------
function say(text, kind = "ok") {
  const m = $("message");
  m.textContent = text;
  m.className = kind;
}

// The bearer token of a server started with --token, kept for this tab only.
function token() {
  return sessionStorage.getItem("urmotion-token") || "";
}

async function api(method, path, body) {
  const headers = body ? { "Content-Type": "application/json" } : {};
  if (token()) headers.Authorization = `Bearer ${token()}`;
  const response = await fetch(path, {
    method,
    headers,
    body: body ? JSON.stringify(body) : undefined,
  });
  const text = await response.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch { data = { detail: text }; }
  if (!response.ok) {
    const problem = data || {};
    if (response.status === 401) $("token").focus();
    const error = new Error(problem.detail || `${response.status} ${response.statusText}`);
    error.problem = problem;
    throw error;
  }
  return data;
}

// ---------- kinematics (the model's modified-DH table, as the server uses it) ----------
function frameOrigins(mdh, q) {
  let R = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
  let p = [0, 0, 0];
  const points = [[0, 0, 0]];
  for (let j = 0; j < 6; j++) {
    const th = q[j] + mdh.theta_offset[j];
    const [ct, st] = [Math.cos(th), Math.sin(th)];
    const [ca, sa] = [Math.cos(mdh.alpha_prev[j]), Math.sin(mdh.alpha_prev[j])];
    const local = [[ct, -st, 0], [st * ca, ct * ca, -sa], [st * sa, ct * sa, ca]];
    const t = [mdh.a_prev[j], -mdh.r[j] * sa, mdh.r[j] * ca];
    p = p.map((v, i) => v + R[i][0] * t[0] + R[i][1] * t[1] + R[i][2] * t[2]);
    R = R.map((row) => [0, 1, 2].map((c) => row[0] * local[0][c] + row[1] * local[1][c] + row[2] * local[2][c]));
    points.push(p.slice());
  }
  const tip = p.map((v, i) => v + R[i][2] * mdh.effector_offset);
  points.push(tip);
  return points;
}

// ---------- 3D view ----------
const view = (() => {
  const el = $("view3d");
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  el.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf3f5f7);
  const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 20);
  camera.up.set(0, 0, 1);
  camera.position.set(0.6, -1.5, 1.1);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.target.set(-0.55, -0.2, 0.35);
  scene.add(new THREE.GridHelper(2, 20, 0xb0b8c0, 0xd9dee3).rotateX(Math.PI / 2));
  scene.add(new THREE.AxesHelper(0.25));
  const linkMaterial = new THREE.LineBasicMaterial({ color: 0x1f2933 });
  const arm = new THREE.Line(new THREE.BufferGeometry(), linkMaterial);
  arm.frustumCulled = false; // its geometry changes every sample
  scene.add(arm);
  const joints = new THREE.Group();
  for (let i = 0; i < 8; i++) {
    const ball = new THREE.Mesh(new THREE.SphereGeometry(0.03), new THREE.MeshBasicMaterial({ color: i === 7 ? 0xd62728 : 0x52606d }));
    joints.add(ball);
  }
  scene.add(joints);
  const effector = new THREE.AxesHelper(0.12);
  scene.add(effector);
  const target = new THREE.AxesHelper(0.1);
  target.visible = false;
  scene.add(target);
  const preview = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0x2ca02c }));
  preview.visible = false;
  preview.frustumCulled = false;
  scene.add(preview);

  function resize() {
    const { clientWidth: w, clientHeight: h } = el;
    renderer.setSize(w, h, false);
    renderer.domElement.style.width = "100%";
    renderer.domElement.style.height = "100%";
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }
  window.addEventListener("resize", resize);
  resize();
  (function loop() {
    controls.update();
    renderer.render(scene, camera);
    requestAnimationFrame(loop);
  })();

  function setPose(object, position, rotation) {
    const m = new THREE.Matrix4().set(
      rotation[0][0], rotation[0][1], rotation[0][2], position[0],
      rotation[1][0], rotation[1][1], rotation[1][2], position[1],
      rotation[2][0], rotation[2][1], rotation[2][2], position[2],
      0, 0, 0, 1);
    object.matrixAutoUpdate = false;
    object.matrix.copy(m);
  }

  return {
    update(state, mdh) {
      const points = frameOrigins(mdh, state.joints.position);
      // The drawn tip against the server's FK: a check that the model table is read right.
      ui.tipError = Math.hypot(...points[7].map((v, i) => v - state.pose.position[i]));
      arm.geometry.setFromPoints(points.map((p) => new THREE.Vector3(...p)));
      points.forEach((p, i) => joints.children[i].position.set(...p));
      setPose(effector, state.pose.position, state.pose.rotation);
    },
    target(move) {
      if (!move || move.ended || !move.target.position) { target.visible = false; return; }
      const r = move.target.rotation || ui.last?.pose.rotation || [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
      setPose(target, move.target.position, r);
      target.visible = true;
    },
    preview(path) {
      preview.geometry.setFromPoints(path.map((p) => new THREE.Vector3(...p.position)));
      preview.visible = path.length > 0;
    },
  };
})();

// ---------- plots ----------
function makePlots(robot) {
  ui.plots.forEach((p) => p.destroy());
  const width = () => Math.max(280, $("plots").clientWidth / 2 - 12);
  const axes = (label) => [{ label: "time (s)" }, { label, size: 60 }];
  const specs = [
    { el: "plot-position", title: "Effector position: actual, desired (dashed)", label: "m",
      series: ["x", "y", "z"].flatMap((n, k) => [{ label: n, stroke: COLORS[k] }, { label: `${n} desired`, stroke: COLORS[k], dash: [6, 4] }]) },
    { el: "plot-errors", title: "Tracking error", label: "mm / mrad",
      series: [{ label: "|e_p| (mm)", stroke: COLORS[0] }, { label: "|e_o| (mrad)", stroke: COLORS[1] }] },
    { el: "plot-joints", title: "Joint angles", label: "rad",
      series: COLORS.map((c, j) => ({ label: `q${j + 1}`, stroke: c })) },
    { el: "plot-velocities", title: "Joint velocities and speed limits (dashed)", label: "rad/s",
      series: [...COLORS.map((c, j) => ({ label: `q̇${j + 1}`, stroke: c })),
        ...[...new Set(robot.speed_limits)].flatMap((l) => [
          { label: `+${l.toFixed(2)}`, stroke: "#999", dash: [4, 4] }, { label: `−${l.toFixed(2)}`, stroke: "#999", dash: [4, 4] }])] },
  ];
  ui.limits = [...new Set(robot.speed_limits)];
  ui.buffers = specs.map((s) => [[], ...s.series.map(() => [])]);
  ui.plots = specs.map((s, i) => {
    $(s.el).innerHTML = "";
    return new uPlot({ title: s.title, width: width(), height: 240, scales: { x: { time: false } }, axes: axes(s.label),
      series: [{ label: "t" }, ...s.series.map((x) => ({ ...x, width: 1.5 }))] }, ui.buffers[i], $(s.el));
  });
}

function pushSample(s) {
  const b = ui.buffers;
  const rows = [
    [...[0, 1, 2].flatMap((k) => [s.pose.position[k], (s.desired || s.pose).position[k]])],
    [s.errors.position * 1e3, s.errors.orientation * 1e3],
    s.joints.position,
    [...s.joints.velocity, ...ui.limits.flatMap((l) => [l, -l])],
  ];
  rows.forEach((values, i) => {
    b[i][0].push(s.time);
    values.forEach((v, k) => b[i][k + 1].push(v));
    while (b[i][0].length && b[i][0][0] < s.time - WINDOW_S) b[i].forEach((a) => a.shift());
  });
  ui.dirty = true;
}

(function redraw() {
  if (ui.dirty) {
    ui.plots.forEach((p, i) => p.setData(ui.buffers[i]));
    ui.dirty = false;
  }
  requestAnimationFrame(redraw);
})();

// ---------- status ----------
function showState(s) {
  ui.last = s;
  ui.samples = (ui.samples || 0) + 1;
  $("s-mode").textContent = s.mode;
  $("s-move").textContent = s.current_move ? `${s.current_move.id} ${s.current_move.phase}` : "none";
  $("s-fault").textContent = s.fault || "none";
  $("s-fault").className = s.fault ? "fault" : "";
  $("clear-fault").hidden = s.mode !== "fault";
  ui.periods.push(s.loop_period);
  if (ui.periods.length > 250) ui.periods.shift();
  const mean = ui.periods.reduce((a, b) => a + b, 0) / ui.periods.length;
  const std = Math.sqrt(ui.periods.reduce((a, b) => a + (b - mean) ** 2, 0) / ui.periods.length);
  $("s-loop").textContent = `${ui.robot.rate_hz} Hz, jitter ${(std * 1e6).toFixed(0)} µs`;
  pushSample(s);
  view.update(s, ui.robot.mdh);
  if (ui.samples === 1) {
    // Fill the forms with where the arm is.
    $("m-here").click();
    $("j-here").click();
  }
}

function connect(robot) {
  ui.robot = robot;
  ui.samples = 0;
  ui.periods = [];
  $("s-backend").textContent = robot.backend;
  $("s-model").textContent = robot.model;
  makePlots(robot);
  if (ui.source) ui.source.close();
  const source = new EventSource(`/v1/robots/${encodeURIComponent(robot.id)}/events?rate=${RATE}`);
  source.addEventListener("state", (e) => showState(JSON.parse(e.data)));
  source.addEventListener("move", (e) => {
    const m = JSON.parse(e.data);
    view.target(m);
    if (m.ended) {
      const err = m.final_position_error != null ? `, position error ${(m.final_position_error * 1e3).toFixed(3)} mm` : "";
      say(`move ${m.id} ${m.phase}${err}${m.reason ? ` (${m.reason})` : ""}`, m.phase === "failed" ? "error" : "ok");
    }
  });
  source.onerror = () => say("the event stream was interrupted; it reconnects by itself", "error");
  ui.source = source;
}

// ---------- forms ----------
function number(id, name) {
  const text = $(id).value.trim();
  if (text === "") return null;
  const value = Number(text);
  return Number.isFinite(value) ? value : text; // let the server say what is wrong with it
}

function rpyRotation(rollDeg, pitchDeg, yawDeg) {
  const [r, p, y] = [rollDeg, pitchDeg, yawDeg].map((d) => (d * Math.PI) / 180);
  const [cr, sr, cp, sp, cy, sy] = [Math.cos(r), Math.sin(r), Math.cos(p), Math.sin(p), Math.cos(y), Math.sin(y)];
  // R = Rz(yaw)·Ry(pitch)·Rx(roll)
  return [
    [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
    [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
    [-sp, cp * sr, cp * cr],
  ];
}

function moveBody(dryRun) {
  const position = ["m-x", "m-y", "m-z"].map((id) => number(id));
  const rpy = ["m-roll", "m-pitch", "m-yaw"].map((id) => number(id));
  const target = { position };
  if (rpy.some((v) => v !== null)) target.rotation = rpyRotation(...rpy.map((v) => (typeof v === "number" ? v : 0)));
  return { target, duration: number("m-duration"), dry_run: dryRun };
}

function jointBody(dryRun) {
  const joints = [0, 1, 2, 3, 4, 5].map((j) => {
    const v = number(`j-${j}`);
    return typeof v === "number" ? (v * Math.PI) / 180 : v;
  });
  return { joints, duration: number("j-duration"), dry_run: dryRun };
}

function showPrediction(p) {
  view.preview(p.path);
  ui.previewPoints = p.path.length;
  const body = $("prediction").querySelector("tbody");
  body.innerHTML = "";
  p.peak_joint_speed.forEach((peak, j) => {
    const tr = document.createElement("tr");
    if (p.speed_margin[j] < 0) tr.className = "over";
    tr.innerHTML = `<td>${j + 1}</td><td>${peak.toFixed(3)}</td><td>${p.speed_limit[j].toFixed(3)}</td><td>${p.speed_margin[j].toFixed(3)}</td>`;
    body.appendChild(tr);
  });
  $("prediction").hidden = false;
  if (p.ok) say(`preview: reachable, arrives at t = ${p.arrival_time?.toFixed(2)} s, smallest singular value ${p.min_singular_value.toFixed(3)}`);
  else say(`preview: it would be refused: ${p.problem.detail}`, "error");
}

async function submit(kind, dryRun) {
  const path = `/v1/robots/${encodeURIComponent(ui.robot.id)}/${kind === "joint" ? "joint_moves" : "moves"}`;
  const body = kind === "joint" ? jointBody(dryRun) : moveBody(dryRun);
  try {
    const answer = await api("POST", path, body);
    if (dryRun) showPrediction(answer);
    else say(`move ${answer.id} ${answer.phase}`);
  } catch (error) {
    say(error.message, "error");
  }
}

$("move-form").addEventListener("submit", (e) => { e.preventDefault(); submit("cartesian", false); });
$("m-preview").addEventListener("click", () => submit("cartesian", true));
$("joint-form").addEventListener("submit", (e) => { e.preventDefault(); submit("joint", false); });
$("j-preview").addEventListener("click", () => submit("joint", true));
$("m-here").addEventListener("click", () => {
  if (!ui.last) return;
  ["m-x", "m-y", "m-z"].forEach((id, k) => ($(id).value = ui.last.pose.position[k].toFixed(4)));
});
$("j-here").addEventListener("click", () => {
  if (!ui.last) return;
  ui.last.joints.position.forEach((q, j) => ($(`j-${j}`).value = ((q * 180) / Math.PI).toFixed(2)));
});
$("stop").addEventListener("click", async () => {
  try {
    const answer = await api("POST", `/v1/robots/${encodeURIComponent(ui.robot.id)}/stop`);
    say(answer.stopped_move ? `stopping move ${answer.stopped_move}` : "stopped (nothing was moving)");
  } catch (error) {
    say(error.message, "error");
  }
});
$("token").value = token();
$("token").addEventListener("change", () => sessionStorage.setItem("urmotion-token", $("token").value.trim()));
$("clear-fault").addEventListener("click", async () => {
  try {
    const state = await api("POST", `/v1/robots/${encodeURIComponent(ui.robot.id)}/clear_fault`);
    say(`fault cleared; the robot is ${state.mode}`);
  } catch (error) {
    say(error.message, "error");
  }
});
for (let j = 0; j < 6; j++) {
  const label = document.createElement("label");
  label.innerHTML = `q${j + 1} <input id="j-${j}" type="text">`;
  $("j-inputs").appendChild(label);
}

// ---------- start ----------
(async () => {
  try {
    ui.robots = await api("GET", "/v1/robots");
  } catch (error) {
    say(`cannot list the robots: ${error.message}`, "error");
    return;
  }
  const select = $("robot");
  for (const r of ui.robots) select.add(new Option(`${r.id} (${r.model})`, r.id));
  select.addEventListener("change", () => connect(ui.robots.find((r) => r.id === select.value)));
  connect(ui.robots[0]);
})();
