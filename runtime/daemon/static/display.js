// tether's live display: one ES module, no build step, nothing fetched but
// the daemon's own API (docs/design.md §9).
//
// Theory of operation. The page is a client like any other: it opens a
// session of its own (POST /v1/sessions), keeps it alive with a small text
// message on its WebSocket every few seconds, and sends moves with its token.
// What it draws is a *snapshot plus the events after it*: GET /v1/state gives
// the cell at event number `seq`; the WebSocket (GET /v1/events?since=N)
// gives every trace event with its `seq`, and each event later than the
// snapshot is applied to it. Every event received is also kept for a while,
// so a fresh snapshot (the page takes one every second, and after every
// reconnection) is brought up to date the same way, and nothing is applied
// twice or lost: on reconnection the WebSocket resumes with `since=<last seq
// received>`.
//
// Moving modules are not drawn from event to event: a started move's path and
// start time (the daemon's clock) say where the module is at every instant,
// by the same closed-form kinematics as tether.model.kinematics, ported here
// line by line. The page estimates the daemon's clock from each snapshot's
// `t` (bounded by the request's round trip) and from every event's `t`
// (which the daemon's clock had passed when the event arrived).

// ----------------------------------------------------------------------------
// Kinematics: a port of tether.model.kinematics (paper §7). Same stages, same
// clamps, same order of floating-point operations.

function bisectRight(xs, x) {
  let lo = 0, hi = xs.length;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (x < xs[mid]) hi = mid; else lo = mid + 1;
  }
  return lo;
}

export class Profile {
  /** pairs: [[a1, v1], [a2, v2], ...] in mm/s^2 and mm/s, velocities increasing. */
  constructor(pairs) {
    if (!Array.isArray(pairs) || pairs.length === 0) throw new Error("a profile needs (a, v) pairs");
    this.pairs = pairs.map(([a, v]) => [Number(a), Number(v)]);
    const speeds = [0.0], times = [0.0], dists = [0.0];
    for (const [a, v] of this.pairs) {
      const v0 = speeds[speeds.length - 1];
      if (!(a > 0 && v > v0)) throw new Error("profile: accelerations positive, velocities increasing");
      times.push(times[times.length - 1] + (v - v0) / a);
      dists.push(dists[dists.length - 1] + (v - v0) * (v + v0) / (2.0 * a));
      speeds.push(v);
    }
    this.accels = this.pairs.map((p) => p[0]);
    this.speeds = speeds;   // v_0 = 0, v_1 .. v_n
    this.times = times;     // T_0 = 0, T_1 .. T_n
    this.dists = dists;     // S_0 = 0, S_1 .. S_n
  }

  /** A(t), clamped into its stage so that it is monotone despite rounding. */
  rampDistanceAt(t) {
    const { times, dists, speeds, accels } = this;
    const k = bisectRight(times, t);
    if (k > accels.length) return dists[dists.length - 1] + speeds[speeds.length - 1] * (t - times[times.length - 1]);
    const tau = t - times[k - 1];
    const s = dists[k - 1] + (speeds[k - 1] + 0.5 * accels[k - 1] * tau) * tau;
    return Math.min(Math.max(s, dists[k - 1]), dists[k]);
  }

  /** A^-1(s) for 0 <= s <= S_n, the stage's quadratic solved without cancellation. */
  rampTimeTo(s) {
    const { times, dists, speeds, accels } = this;
    const k = bisectRight(dists, s);
    if (k > accels.length) return times[times.length - 1];
    const h = s - dists[k - 1], v0 = speeds[k - 1], a = accels[k - 1];
    const tau = h > 0.0 ? 2.0 * h / (v0 + Math.sqrt(v0 * v0 + 2.0 * a * h)) : 0.0;
    return Math.min(times[k - 1] + tau, times[k]);
  }

  /** [t_a, t_c]: time on the acceleration curve and time cruising for a segment of length d. */
  phases(d) {
    if (!(d >= 0.0 && d < Infinity)) throw new Error(`segment length must be finite and >= 0, got ${d}`);
    const sn = this.dists[this.dists.length - 1];
    if (d >= 2.0 * sn) return [this.times[this.times.length - 1], (d - 2.0 * sn) / this.speeds[this.speeds.length - 1]];
    return [this.rampTimeTo(0.5 * d), 0.0];
  }

  segmentTime(d) {
    const [ta, tc] = this.phases(d);
    return 2.0 * ta + tc;
  }

  /** Distance travelled t seconds into a segment of length d, clamped to [0, d]. */
  distanceAt(d, t) {
    const [ta, tc] = this.phases(d);
    const total = 2.0 * ta + tc;
    if (t <= 0.0) return 0.0;
    if (t >= total) return d;
    const back = total - t;   // the deceleration mirrors the ramp
    if (back < ta) return d - this.rampDistanceAt(back);
    return Math.min(this.rampDistanceAt(t), d - this.rampDistanceAt(ta));
  }
}

function segLength(p, q) {
  return Math.hypot(q[0] - p[0], q[1] - p[1]);
}

/** [i, elapsed, d]: segment i is in progress, started `elapsed` s ago, of length d. */
function locate(profile, points, t) {
  if (points.length === 0) throw new Error("a path needs at least one point");
  let start = 0.0;
  for (let i = 0; i < points.length - 1; i++) {
    const d = segLength(points[i], points[i + 1]);
    const end = start + profile.segmentTime(d);
    if (t < end) return [i, t - start, d];
    start = end;
  }
  return [points.length - 1, t - start, 0.0];
}

/** Total time of a path; every via point is a full stop. */
export function pathTime(profile, points) {
  if (points.length === 0) throw new Error("a path needs at least one point");
  let total = 0.0;
  for (let i = 0; i < points.length - 1; i++) total += profile.segmentTime(segLength(points[i], points[i + 1]));
  return total;
}

function pointOn(p, q, s, d) {
  if (s <= 0.0) return [p[0], p[1]];
  if (s >= d) return [q[0], q[1]];
  const f = s / d;
  return [p[0] + (q[0] - p[0]) * f, p[1] + (q[1] - p[1]) * f];
}

/** Position t seconds after the path started: its first point before, its last after. */
export function positionAt(profile, points, t) {
  const [i, elapsed, d] = locate(profile, points, t);
  if (i === points.length - 1) return [points[i][0], points[i][1]];
  return pointOn(points[i], points[i + 1], profile.distanceAt(d, elapsed), d);
}

/** The index of the segment in progress (points.length - 1 once finished). */
export function segmentIndexAt(profile, points, t) {
  return locate(profile, points, t)[0];
}

// ----------------------------------------------------------------------------
// Geometry of a module (docs/design.md §1): the footprint is centred at
// at - tool; the shadow extends the footprint to the cable edge.

const STATES = ["idle", "waiting", "committed", "moving"];
const ATTRIBUTES = [
  ["notify", "notify", "Send a Notify event when the move completes"],
  ["immediate", "immediate", "Only if it can start at once; otherwise it is discarded with a reason"],
  ["non_disturbing", "non-disturbing", "Never displace other modules to make way"],
  ["straight_line", "straight line", "Only a straight path from here to there"],
  ["acquire", "acquire", "Own the module after this move: others' requests for it wait"],
  ["release", "release", "Give up ownership of the module with this move"],
];

function footprint(m, at) {
  const [w, h] = m.size, [tx, ty] = m.tool || [0, 0];
  const cx = at[0] - tx, cy = at[1] - ty;
  return { x0: cx - w / 2, y0: cy - h / 2, x1: cx + w / 2, y1: cy + h / 2, cx, cy };
}

function cableStrip(m, f, W, H) {
  switch (m.cable) {
    case "south": return { x0: f.x0, y0: 0, x1: f.x1, y1: f.y0 };
    case "north": return { x0: f.x0, y0: f.y1, x1: f.x1, y1: H };
    case "west": return { x0: 0, y0: f.y0, x1: f.x0, y1: f.y1 };
    default: return { x0: f.x1, y0: f.y0, x1: W, y1: f.y1 };   // east
  }
}

/** A round step near x: 1, 2 or 5 times a power of ten. */
function niceStep(x) {
  const p = 10 ** Math.floor(Math.log10(x)), f = x / p;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p;
}

function fmt(v, digits = 1) {
  return Number(v).toFixed(digits);
}

function short(sid, keep = 7) {
  return sid.length > keep + 1 ? `${sid.slice(0, keep)}…` : sid;
}

function pt(p) {
  return `(${fmt(p[0])}, ${fmt(p[1])})`;
}

// ----------------------------------------------------------------------------
// The cell as this page knows it: the last snapshot plus the events after it.

class Cell {
  constructor() {
    this.loaded = false;
    this.seq = 0;                 // the last event reflected in the modules
    this.modules = new Map();     // id -> module (see load)
    this.order = [];
    this.requests = new Map();    // rid -> {module, process, to, attributes}, as far as seen
    this.moves = new Map();       // move id -> history entry, for the timeline
    this.incident = null;
    this.stats = null;
    this.sessions = 0;
    this.workspace = null;
    this.profile = null;
    this.profilePairs = null;
  }

  load(doc) {
    this.workspace = { width: Number(doc.workspace.width), height: Number(doc.workspace.height),
                       clearance: Number(doc.workspace.clearance || 0) };
    if (JSON.stringify(doc.profile) !== JSON.stringify(this.profilePairs)) {
      this.profilePairs = doc.profile;
      this.profile = new Profile(doc.profile);
    }
    const seen = new Set();
    this.order = [];
    for (const d of doc.modules) {
      const m = this.modules.get(d.id) || { id: d.id };
      Object.assign(m, { at: d.at, size: d.size, cable: d.cable, tool: d.tool || [0, 0], state: d.state,
                         owner: d.owner, queue: (d.queue || []).map((q) => ({ ...q })), move: null });
      if (d.move) m.move = { ...d.move, path: d.move.path.map((p) => [p[0], p[1]]) };
      for (const q of m.queue) {
        const r = this.requests.get(q.id);
        if (r) r.module = d.id; else this.requests.set(q.id, { module: d.id, process: q.session });
      }
      if (m.move) this.historyFromState(m);
      this.modules.set(d.id, m);
      this.order.push(d.id);
      seen.add(d.id);
    }
    for (const id of [...this.modules.keys()]) if (!seen.has(id)) this.modules.delete(id);
    this.seq = doc.seq;
    this.incident = doc.incident || null;
    this.stats = doc.stats || null;
    this.sessions = doc.sessions;
    this.loaded = true;
  }

  historyFromState(m) {
    const h = this.moves.get(m.move.id);
    if (h) {
      if (m.move.started != null && h.start == null) h.start = m.move.started;
      return;
    }
    this.moves.set(m.move.id, { id: m.move.id, module: m.id, request: m.move.request, commit: m.move.started,
                                start: m.move.started, end: null, path: m.move.path,
                                predictedFinish: m.move.predicted_finish, displaced: false });
  }

  /** An event's effect on the timeline's history (every event, old or new). */
  record(ev) {
    switch (ev.action) {
      case "Submit":
        if (!this.requests.has(ev.request)) {
          this.requests.set(ev.request, { module: ev.module, process: ev.process, to: ev.to, attributes: ev.attributes });
        } else Object.assign(this.requests.get(ev.request), { to: ev.to, attributes: ev.attributes, process: ev.process });
        break;
      case "Commit": {
        const r = this.requests.get(ev.request);
        this.moves.set(ev.move, { id: ev.move, module: ev.module, request: ev.request, commit: ev.t, start: null,
                                  end: null, path: ev.path, predictedStart: ev.predicted_start,
                                  predictedFinish: ev.predicted_finish, displaced: !!r && r.module !== ev.module });
        break;
      }
      case "Start": {
        const h = this.moves.get(ev.move);
        if (h) h.start = ev.t;
        break;
      }
      case "Complete": {
        const h = this.moves.get(ev.move);
        if (h) h.end = ev.t;
        break;
      }
      case "Halt":
        for (const h of this.moves.values()) if (h.start != null && h.end == null) { h.end = ev.t; h.halted = true; }
        break;
      default:
    }
  }

  /** An event later than the snapshot: its effect on the modules. */
  apply(ev) {
    const touched = [];
    const unqueue = (rid) => {
      for (const m of this.modules.values()) {
        const k = m.queue.findIndex((q) => q.id === rid);
        if (k >= 0) { m.queue.splice(k, 1); touched.push(m); }
      }
    };
    switch (ev.action) {
      case "Submit": {
        const m = this.modules.get(ev.module);
        const legal = m && !(ev.attributes || []).includes("immediate");   // immediate ones are never queued
        if (legal && !m.queue.some((q) => q.id === ev.request)) {
          // What the scheduler says of a request just queued (the next snapshot says it exactly).
          const why = m.owner && m.owner !== ev.process ? `module ${m.id} is owned by ${m.owner}`
            : m.move ? `module ${m.id} is busy` : "its turn";
          m.queue.push({ id: ev.request, session: ev.process, waiting_for: why });
          touched.push(m);
        }
        break;
      }
      case "Reject": case "Cancel":
        unqueue(ev.request);
        break;
      case "Commit": {
        const m = this.modules.get(ev.module);
        if (!m) break;
        m.move = { id: ev.move, request: ev.request, path: ev.path.map((p) => [p[0], p[1]]), started: null,
                   predicted_finish: ev.predicted_finish };
        const k = m.queue.findIndex((q) => q.id === ev.request);
        if (k >= 0) m.queue.splice(k, 1);
        touched.push(m);
        break;
      }
      case "Start": {
        for (const m of this.modules.values()) {
          if (m.move && m.move.id === ev.move) { m.move.started = ev.t; touched.push(m); }
        }
        break;
      }
      case "Complete": {
        const m = this.modules.get(ev.module);
        if (!m) break;
        m.at = ev.at;
        m.move = null;
        m.owner = ev.owner;
        touched.push(m);
        break;
      }
      case "Leave":
        for (const m of this.modules.values()) if (m.owner === ev.process) { m.owner = null; touched.push(m); }
        break;
      case "Halt":
        this.incident = { t: ev.t, reason: ev.reason };
        for (const [id, p] of Object.entries(ev.at || {})) {
          const m = this.modules.get(id);
          if (m) { m.at = p; touched.push(m); }
        }
        break;
      default:
    }
    for (const m of touched) m.state = derivedState(m);
  }

  prune(now, keep = 180) {
    for (const [id, h] of this.moves) if (h.end != null && h.end < now - keep) this.moves.delete(id);
    if (this.requests.size > 5000) {
      const queued = new Set([...this.modules.values()].flatMap((m) => m.queue.map((q) => q.id)));
      for (const id of [...this.requests.keys()].slice(0, this.requests.size - 2000)) {
        if (!queued.has(id)) this.requests.delete(id);
      }
    }
  }
}

/** The paper's module state (§3.2), as tether.model.scheduler.State.module_state says it. */
function derivedState(m) {
  if (m.move) return m.move.started != null ? "moving" : "committed";
  const serviceable = m.owner ? m.queue.filter((q) => q.session === m.owner) : m.queue;
  return serviceable.length ? "waiting" : "idle";
}

/** Where module m is at daemon time `now`. */
function positionOf(cell, m, now) {
  if (m.move && m.move.started != null && !cell.incident) {
    return positionAt(cell.profile, m.move.path, now - m.move.started);
  }
  return m.at;
}

// ----------------------------------------------------------------------------
// The daemon's clock, estimated: a snapshot's t lies between the local times
// its request left and its answer came; an event's t is behind the daemon's
// clock when it arrives.

class DaemonClock {
  constructor() { this.lo = -Infinity; this.hi = Infinity; this.at = 0; }

  local() { return performance.now() / 1000; }

  /** The two clocks may drift apart a little (NTP slews the daemon's): old bounds loosen. */
  widen() {
    const t = this.local(), dt = Math.max(0, t - this.at);
    this.at = t;
    this.lo -= 5e-4 * dt;
    this.hi += 5e-4 * dt;
  }

  snapshot(t, sent, received) {
    this.widen();
    const lo = t - received, hi = t - sent;
    if (lo > this.hi || hi < this.lo) { this.lo = lo; this.hi = hi; return; }   // the clock stepped: start afresh
    this.lo = Math.max(this.lo, lo);
    this.hi = Math.min(this.hi, hi);
  }

  event(t) {
    this.widen();
    const lo = t - this.local();
    if (lo > this.hi) this.hi = lo + 0.001;
    this.lo = Math.max(this.lo, lo);
  }

  now() {
    if (!Number.isFinite(this.lo)) return Number.isFinite(this.hi) ? this.local() + this.hi : 0;
    const offset = Number.isFinite(this.hi) ? (this.lo + this.hi) / 2 : this.lo;
    return this.local() + offset;
  }
}

// ----------------------------------------------------------------------------
// Talking to the daemon.

class ApiFailure extends Error {
  constructor(status, code, message) {
    super(message);
    this.status = status;
    this.code = code;
  }
}

const SESSION_KEY = "tether.display.session";
const LEASE = 120;              // s: a hidden tab's timers may run once a minute only; the WebSocket renews it
const KEEPALIVE_MS = 5000;
const STATE_EVERY_MS = 1000;
const HISTORY_EVENTS = 2000;    // events replayed at first connection, for the timeline
const RECENT_EVENTS = 4000;     // events kept to bring a fresh snapshot up to date

class Connection {
  constructor(display) {
    this.d = display;
    this.session = null;          // {id, token}
    this.ws = null;
    this.live = false;
    this.lastSeq = null;          // the last event received (the next socket resumes after it)
    this.recent = [];             // events received, oldest first
    this.backoff = 250;
    this.hold = false;            // debug: stay disconnected until released
    this.connecting = null;
    this.debug = { seqs: [], connects: 0, urls: [], sessions: [] };
    try { this.session = JSON.parse(sessionStorage.getItem(SESSION_KEY)); } catch { this.session = null; }
  }

  async api(method, path, body, auth = true) {
    const headers = { Accept: "application/json" };
    if (body !== undefined) headers["Content-Type"] = "application/json";
    if (auth && this.session) headers.Authorization = `Bearer ${this.session.token}`;
    let response;
    try {
      response = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body),
                                     cache: "no-store" });
    } catch (exc) {
      throw new ApiFailure(0, "unreachable", "the daemon does not answer");
    }
    let doc = null;
    try { doc = await response.json(); } catch { doc = null; }
    if (!response.ok) {
      const err = (doc && doc.error) || {};
      throw new ApiFailure(response.status, err.code || "error", err.message || response.statusText);
    }
    return doc;
  }

  async newSession() {
    const doc = await this.api("POST", "/v1/sessions", { lease: LEASE }, false);
    this.session = { id: doc.id, token: doc.token };
    this.debug.sessions.push(doc.id);
    try { sessionStorage.setItem(SESSION_KEY, JSON.stringify(this.session)); } catch { /* private mode */ }
    this.d.sessionChanged();
  }

  /** The page's session, checked (a refused token means a new session); answers its moves. */
  async ensureSession() {
    if (this.session) {
      try {
        return await this.api("GET", "/v1/moves");
      } catch (exc) {
        if (exc.status !== 401) throw exc;
        this.d.note("info", `The daemon no longer knows session ${this.session.id} (${exc.message}); opening a new one.`);
        this.session = null;
      }
    }
    await this.newSession();
    return { moves: [] };
  }

  async fetchState() {
    const sent = performance.now() / 1000;
    const doc = await this.api("GET", "/v1/state", undefined, false);
    this.d.clock.snapshot(doc.t, sent, performance.now() / 1000);
    return doc;
  }

  /** The snapshot, then every event received after it (so a snapshot never takes back what was seen). */
  adopt(doc) {
    const cell = this.d.cell;
    cell.load(doc);
    for (const ev of this.recent) {
      if (ev.seq > cell.seq) { cell.apply(ev); cell.seq = ev.seq; }
    }
    this.d.changed();
  }

  async refreshState() {
    const doc = await this.fetchState();
    this.adopt(doc);
  }

  start() {
    if (!this.connecting) this.connecting = this.connect().finally(() => { this.connecting = null; });
    return this.connecting;
  }

  async connect() {
    this.d.setConnection(this.debug.connects ? "reconnecting" : "connecting");
    for (;;) {
      if (this.hold) return;
      try {
        const mine = await this.ensureSession();
        if (this.lastSeq === null) {
          const doc = await this.fetchState();
          this.adopt(doc);
          this.lastSeq = Math.max(0, doc.seq - HISTORY_EVENTS);
        }
        await this.openSocket();
        const doc = await this.fetchState();
        if (doc.seq < this.lastSeq) {   // a daemon with another journal: start afresh
          this.hold = true;
          location.reload();
          return;
        }
        this.adopt(doc);
        this.d.ownFromList(mine.moves || []);
        this.backoff = 250;
        this.d.setConnection("live");
        return;
      } catch (exc) {
        if (this.ws) {   // half opened: closed quietly, this loop tries again
          const ws = this.ws;
          this.ws = null;
          this.live = false;
          ws.onclose = null;
          try { ws.close(); } catch { /* closed already */ }
        }
        this.d.setConnection("retrying", exc.message || String(exc));
        await new Promise((r) => setTimeout(r, this.backoff));
        this.backoff = Math.min(this.backoff * 2, 4000);
      }
    }
  }

  openSocket() {
    return new Promise((resolve, reject) => {
      const scheme = location.protocol === "https:" ? "wss" : "ws";
      const since = this.lastSeq;
      const url = `${scheme}://${location.host}/v1/events?since=${since}&token=${encodeURIComponent(this.session.token)}`;
      this.debug.urls.push(url.replace(/token=[^&]*/, "token=..."));
      const ws = new WebSocket(url);
      this.ws = ws;
      let opened = false;
      ws.onopen = () => {
        opened = true;
        this.live = true;
        this.debug.connects += 1;
        resolve();
      };
      ws.onmessage = (msg) => {
        let ev;
        try { ev = JSON.parse(msg.data); } catch { return; }
        this.receive(ev);
      };
      ws.onclose = (e) => {
        this.live = false;
        if (this.ws === ws) this.ws = null;
        if (!opened) { reject(new Error("the event stream could not be opened")); return; }
        const why = e.code === 1001 ? "the daemon is shutting down" : e.code === 1008 ? "this page fell behind"
          : e.reason || `connection closed (${e.code})`;
        this.d.setConnection("down", why);
        if (!this.hold) setTimeout(() => this.start(), 200);
      };
      ws.onerror = () => { /* onclose follows and says what to do */ };
    });
  }

  receive(ev) {
    if (typeof ev.seq !== "number") return;
    if (ev.seq <= this.lastSeq) return;                      // a replay we had already
    if (ev.seq !== this.lastSeq + 1) {                       // a gap: never expected; resume before it
      this.debug.gaps = (this.debug.gaps || 0) + 1;
      if (this.ws) this.ws.close(4000, "gap");
      return;
    }
    this.lastSeq = ev.seq;
    this.debug.seqs.push(ev.seq);
    if (this.debug.seqs.length > 20000) this.debug.seqs.splice(0, 10000);
    if (typeof ev.t === "number") this.d.clock.event(ev.t);
    this.recent.push(ev);
    if (this.recent.length > RECENT_EVENTS) this.recent.splice(0, this.recent.length - RECENT_EVENTS / 2);
    const cell = this.d.cell;
    cell.record(ev);
    if (cell.loaded && ev.seq > cell.seq) { cell.apply(ev); cell.seq = ev.seq; }
    this.d.ownEvent(ev);
    this.d.changed();
    if (ev.action === "Submit" || ev.action === "Commit" || ev.action === "Complete") this.soon();
  }

  /** A fresh snapshot shortly (queues' reasons, owners), once for a burst of events. */
  soon() {
    if (this.soonTimer) return;
    this.soonTimer = setTimeout(() => {
      this.soonTimer = null;
      if (this.live) this.refreshState().catch(() => {});
    }, 150);
  }

  keepalive() {
    if (this.ws && this.live) {
      try { this.ws.send("ping"); } catch { /* onclose deals with it */ }
    }
  }

  /** Debug hook: close the WebSocket; with hold, stay away until release(). */
  drop(hold = false) {
    this.hold = hold;
    if (this.ws) this.ws.close(4001, "closed by the page");
  }

  release() {
    this.hold = false;
    return this.start();
  }
}

// ----------------------------------------------------------------------------
// The view.

const SVG = "http://www.w3.org/2000/svg";
const TIMELINE_SPAN = 30;    // s of history on the timeline
const TIMELINE_AHEAD = 4;    // s of what is planned

function el(tag, attrs = {}, parent = null, text = null) {
  const e = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== null) e.textContent = text;
  if (parent) parent.appendChild(e);
  return e;
}

function h(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else if (v !== null && v !== undefined && v !== false) e.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children) if (c !== null && c !== undefined) e.append(c);
  return e;
}

const RANK = { queued: 0, committed: 1, moving: 2, done: 3, rejected: 3, cancelled: 3 };

class Display {
  constructor(root) {
    this.root = root;
    this.cell = new Cell();
    this.clock = new DaemonClock();
    this.conn = new Connection(this);
    this.selected = null;
    this.attributes = new Set();
    this.own = new Map();          // rid -> the page's own request
    this.views = new Map();        // module id -> its SVG elements
    this.drawnLayout = null;
    this.dirty = true;
    this.stateLog = [];            // [module, state] as drawn, for tests
    this.lastTimeline = 0;
    this.hover = null;
    this.q = (sel) => root.querySelector(sel);
    this.platenSvg = this.q("#platen");
    this.timelineSvg = this.q("#timeline");
    this.buildControls();
    this.bindPlaten();
    document.addEventListener("keydown", (e) => {
      if (e.key === "Escape" && this.selected) { this.select(null); e.preventDefault(); }
    });
    setInterval(() => this.conn.keepalive(), KEEPALIVE_MS);
    setInterval(() => this.periodic(), STATE_EVERY_MS);
    requestAnimationFrame(() => this.frame());
  }

  // -- connection state and notices ----------------------------------------

  /** kind: live, connecting, reconnecting, down (why: what closed it), retrying (why: the last attempt). */
  setConnection(kind, why = "") {
    const pill = this.q("[data-connection-state]");
    const shown = kind === "retrying" ? "down" : kind;
    pill.dataset.connectionState = shown;
    pill.textContent = { live: "live", connecting: "connecting…", reconnecting: "reconnecting…", down: "disconnected" }[shown];
    const notice = this.q("[data-connection]");
    if (kind === "live") {
      notice.hidden = true;
      this.q("[data-connection-reason]").textContent = "";
      this.q("[data-connection-retry]").textContent = "";
    } else if (kind === "down") {
      notice.hidden = false;
      this.q("[data-connection-reason]").textContent = why ? ` (${why})` : "";
      this.q("[data-connection-retry]").textContent = "";
    } else if (kind === "retrying") {
      notice.hidden = false;
      if (!this.q("[data-connection-reason]").textContent) this.q("[data-connection-reason]").textContent = ` (${why})`;
      this.q("[data-connection-retry]").textContent = ` Last attempt: ${why}.`;
    }
    document.body.classList.toggle("offline", kind !== "live");
  }

  sessionChanged() {
    const s = this.conn.session;
    this.q("[data-session]").textContent = s ? s.id : "–";
  }

  note(kind, text, extra = null) {
    const list = this.q("[data-messages]");
    const li = h("li", { class: `msg ${kind}`, "data-message": kind },
      h("span", { class: "msg-text" }, text),
      h("button", { class: "msg-close", title: "dismiss", "aria-label": "dismiss", onclick: () => li.remove() }, "×"));
    if (extra) li.dataset.request = extra;
    list.prepend(li);
    while (list.children.length > 6) list.lastChild.remove();
    this.q("[data-messages-empty]").hidden = list.children.length > 0;
  }

  // -- the page's own requests ---------------------------------------------

  ownFromList(moves) {
    for (const m of moves) {
      const mine = this.own.get(m.id);
      if (!mine || RANK[m.status] >= RANK[mine.status]) this.own.set(m.id, { ...(mine || {}), ...m });
    }
    this.renderOwn();
  }

  ownUpdate(rid, patch) {
    const mine = this.own.get(rid);
    if (!mine) return;
    if (patch.status && RANK[patch.status] < RANK[mine.status]) return;   // never back
    Object.assign(mine, patch);
  }

  ownEvent(ev) {
    switch (ev.action) {
      case "Reject": this.ownUpdate(ev.request, { status: "rejected", reason: ev.reason }); break;
      case "Cancel": this.ownUpdate(ev.request, { status: "cancelled" }); break;
      case "Notify": this.ownUpdate(ev.request, { notified: true }); break;
      case "Commit": {
        const mine = this.own.get(ev.request);
        if (mine && mine.module === ev.module) {
          this.ownUpdate(ev.request, { status: "committed", move: ev.move, path: ev.path, predicted_finish: ev.predicted_finish });
        }
        break;
      }
      default:
        for (const [rid, mine] of this.own) {
          if (mine.move !== ev.move) continue;
          if (ev.action === "Start") this.ownUpdate(rid, { status: "moving", started: ev.t });
          if (ev.action === "Complete") this.ownUpdate(rid, { status: "done", finished: ev.t });
        }
    }
  }

  async send(moduleId, to) {
    const attributes = ATTRIBUTES.map(([name]) => name).filter((n) => this.attributes.has(n));
    const label = `${moduleId} → ${pt(to)}`;
    try {
      const m = await this.conn.api("POST", "/v1/moves", { module: moduleId, to, attributes });
      const known = this.own.get(m.id);
      this.own.set(m.id, { ...(known || {}), ...m, sentAt: Date.now() });
      for (const ev of this.conn.recent) {   // what the socket said before this answer came
        if (ev.request === m.id || (ev.move && ev.move === this.own.get(m.id).move)) this.ownEvent(ev);
      }
      if (m.status === "rejected") this.note("rejected", `${label} rejected: ${m.reason}`, m.id);
      else if (m.status === "queued") this.note("info", `${label} queued as ${m.id}: waits for ${m.waiting_for || "its turn"}`, m.id);
      this.renderOwn();
    } catch (exc) {
      if (exc.status === 401) {
        this.note("error", `${label} not sent: the session was refused (${exc.message}); reconnecting with a new one`);
        this.conn.session = null;
        this.conn.start();
      } else {
        this.note("error", `${label} not sent: ${exc.message}${exc.status ? ` (${exc.status} ${exc.code})` : ""}`);
      }
    }
  }

  async cancel(rid) {
    try {
      const m = await this.conn.api("DELETE", `/v1/moves/${encodeURIComponent(rid)}`);
      this.ownUpdate(rid, m);
      this.note("info", `${rid} cancelled`);
    } catch (exc) {
      this.note("error", `${rid} could not be cancelled: ${exc.message}`);
    }
    this.renderOwn();
  }

  // -- controls --------------------------------------------------------------

  buildControls() {
    const box = this.q("[data-attributes]");
    for (const [name, label, tip] of ATTRIBUTES) {
      const b = h("button", { class: "chip", type: "button", "data-attribute": name, "aria-pressed": "false", title: tip }, label);
      b.addEventListener("click", () => {
        const on = !this.attributes.has(name);
        if (on) this.attributes.add(name); else this.attributes.delete(name);
        if (on && name === "acquire") this.attributes.delete("release");
        if (on && name === "release") this.attributes.delete("acquire");
        for (const c of box.querySelectorAll("[data-attribute]")) c.setAttribute("aria-pressed", String(this.attributes.has(c.dataset.attribute)));
      });
      box.append(b);
    }
  }

  select(id) {
    this.selected = id;
    this.hover = null;
    for (const [mid, v] of this.views) v.g.classList.toggle("selected", mid === id);
    const hint = this.q("[data-hint]");
    if (id) {
      hint.innerHTML = "";
      hint.append(h("strong", {}, id), " selected: click its destination on the platen ",
        h("kbd", {}, "Esc"), " cancels");
    } else {
      hint.textContent = "Click a module, then its destination on the platen.";
    }
    hint.classList.toggle("active", !!id);
    this.q("[data-selected]").textContent = id || "none";
    this.renderGhost();
    this.renderModulesList();
  }

  /** Workspace coordinates (mm, y up) of a pointer event on the platen SVG. */
  toWorkspace(evt) {
    const ctm = this.platenSvg.getScreenCTM();
    if (!ctm || !this.cell.workspace) return null;
    const p = new DOMPoint(evt.clientX, evt.clientY).matrixTransform(ctm.inverse());
    return [p.x, this.cell.workspace.height - p.y];
  }

  bindPlaten() {
    const svg = this.platenSvg;
    svg.addEventListener("click", (evt) => {
      const target = evt.target.closest("[data-module]");
      if (!this.selected) {
        if (target) this.select(target.dataset.module);
        return;
      }
      if (target && target.dataset.module === this.selected) { this.select(null); return; }
      const p = this.toWorkspace(evt);
      const ws = this.cell.workspace;
      if (!p || p[0] < 0 || p[1] < 0 || p[0] > ws.width || p[1] > ws.height) return;   // the margin, not the platen
      const to = [Math.round(p[0] * 10) / 10, Math.round(p[1] * 10) / 10];
      const id = this.selected;
      this.select(null);
      this.send(id, to);
    });
    svg.addEventListener("mousemove", (evt) => {
      const p = this.toWorkspace(evt);
      const ws = this.cell.workspace;
      const inside = p && p[0] >= 0 && p[1] >= 0 && p[0] <= ws.width && p[1] <= ws.height;
      this.q("[data-cursor]").textContent = inside ? `x ${fmt(p[0])}  y ${fmt(p[1])} mm` : "";
      this.hover = inside && this.selected ? p : null;
      this.renderGhost();
    });
    svg.addEventListener("mouseleave", () => { this.hover = null; this.q("[data-cursor]").textContent = ""; this.renderGhost(); });
  }

  // -- the platen ------------------------------------------------------------

  layout() {
    const { width: W, height: H } = this.cell.workspace;
    const key = `${W}x${H}:${this.cell.order.join(",")}`;
    if (key === this.drawnLayout) return;
    this.drawnLayout = key;
    const svg = this.platenSvg;
    svg.innerHTML = "";
    this.views.clear();
    const M = Math.max(W, H) * 0.045;
    svg.setAttribute("viewBox", `${-M} ${-M} ${W + 2 * M} ${H + 2 * M}`);
    this.sy = (y) => H - y;
    const defs = el("defs", {}, svg);
    const major = niceStep(Math.max(W, H) / 12), fine = major / 4;   // 100 mm and 25 mm on the demo cell
    const pat = el("pattern", { id: "grid", x: 0, y: H % fine, width: fine, height: fine, patternUnits: "userSpaceOnUse" }, defs);
    el("path", { d: `M ${fine} 0 L 0 0 0 ${fine}`, fill: "none", class: "grid-fine" }, pat);
    const halo = el("filter", { id: "halo", x: "-30%", y: "-30%", width: "160%", height: "160%" }, defs);
    el("feDropShadow", { dx: 0, dy: 0, stdDeviation: M * 0.11, "flood-color": "#ffffff", "flood-opacity": 0.9 }, halo);
    el("rect", { x: 0, y: 0, width: W, height: H, class: "platen", "data-platen": "", "data-width": W, "data-height": H }, svg);
    el("rect", { x: 0, y: 0, width: W, height: H, fill: "url(#grid)", class: "grid" }, svg);
    const lines = el("g", { class: "grid-major", "stroke-width": M * 0.026 }, svg);
    for (let x = major; x < W - 1e-9; x += major) el("line", { x1: x, y1: 0, x2: x, y2: H }, lines);
    for (let y = major; y < H - 1e-9; y += major) el("line", { x1: 0, y1: this.sy(y), x2: W, y2: this.sy(y) }, lines);
    el("rect", { x: 0, y: 0, width: W, height: H, class: "platen-edge", "stroke-width": M * 0.055 }, svg);
    const ticks = el("g", { class: "ticks", "font-size": M * 0.28 }, svg);
    const step = major * 2;
    const label = (v) => String(Math.round(v * 1000) / 1000);
    for (let x = 0; x <= W + 1e-9; x += step) el("text", { x, y: H + M * 0.62, "text-anchor": "middle" }, ticks, label(x));
    for (let y = 0; y <= H + 1e-9; y += step) el("text", { x: -M * 0.2, y: this.sy(y) + M * 0.1, "text-anchor": "end" }, ticks, label(y));
    const edges = el("g", { class: "edge-label", "font-size": M * 0.28 }, svg);
    el("text", { x: W / 2, y: -M * 0.35, "text-anchor": "middle" }, edges, "north");
    el("text", { x: W + M * 0.35, y: H / 2, "text-anchor": "middle", transform: `rotate(90 ${W + M * 0.35} ${H / 2})` }, edges, "east");
    el("text", { x: -M * 0.62, y: H / 2, "text-anchor": "middle", transform: `rotate(-90 ${-M * 0.62} ${H / 2})` }, edges, "west");
    this.layers = {
      cables: el("g", { class: "cables" }, svg),
      paths: el("g", { class: "paths" }, svg),
      queued: el("g", { class: "queued-marks" }, svg),
      modules: el("g", { class: "modules" }, svg),
      labels: el("g", { class: "labels" }, svg),
      ghost: el("g", { class: "ghost" }, svg),
    };
    const fs = Math.min(...this.cell.order.map((id) => Math.min(...this.cell.modules.get(id).size))) || 100;
    this.fontSize = Math.max(8, Math.min(fs * 0.2, 26));
    for (const id of this.cell.order) {
      const m = this.cell.modules.get(id);
      const v = {};
      v.cable = el("g", { class: "cable", "data-cable": id, "data-edge": m.cable }, this.layers.cables);
      v.strip = el("rect", {}, v.cable);
      v.cord = el("line", {}, v.cable);
      v.path = el("g", { class: "path", "data-path": id }, this.layers.paths);
      v.pathLabel = el("g", { class: "path-label" }, this.layers.labels);
      v.g = el("g", { "data-module": id, "data-state": m.state, class: `module state-${m.state}`, tabindex: 0, role: "button",
                      "aria-label": `module ${id}` }, this.layers.modules);
      const [w, hh] = m.size;
      // The footprint exactly (no stroke, so its box is the footprint), then its outline over it.
      v.body = el("rect", { "data-footprint": "", x: -w / 2, y: -hh / 2, width: w, height: hh, rx: Math.min(w, hh) * 0.08, class: "footprint" }, v.g);
      el("rect", { x: -w / 2, y: -hh / 2, width: w, height: hh, rx: Math.min(w, hh) * 0.08, class: "outline" }, v.g);
      v.inner = el("rect", { x: -w / 2 + 5, y: -hh / 2 + 5, width: Math.max(0, w - 10), height: Math.max(0, hh - 10),
                             rx: Math.min(w, hh) * 0.06, class: "footprint-inner" }, v.g);
      const edgeBar = { south: [-w / 2, hh / 2 - 6, w, 6], north: [-w / 2, -hh / 2, w, 6],
                        west: [-w / 2, -hh / 2, 6, hh], east: [w / 2 - 6, -hh / 2, 6, hh] }[m.cable];
      el("rect", { x: edgeBar[0], y: edgeBar[1], width: edgeBar[2], height: edgeBar[3], class: "cable-side" }, v.g);
      const f = Math.min(this.fontSize, hh / 4.6);
      v.label = el("text", { class: "module-id", x: 0, y: -hh / 2 + f * 1.3, "text-anchor": "middle", "font-size": f * 1.1 }, v.g, id);
      v.stateText = el("text", { class: "module-state", x: 0, y: hh / 2 - f * 1.05, "text-anchor": "middle", "font-size": f * 0.68 }, v.g, m.state);
      v.ownerText = el("text", { class: "module-owner", x: 0, y: hh / 2 - f * 0.35, "text-anchor": "middle", "font-size": f * 0.6 }, v.g, "");
      const [tx, ty] = m.tool || [0, 0];
      v.poi = el("g", { class: "poi", "data-poi": "", transform: `translate(${tx} ${-ty})` }, v.g);
      el("circle", { r: f * 0.22 }, v.poi);
      el("line", { x1: -f * 0.45, y1: 0, x2: f * 0.45, y2: 0 }, v.poi);
      el("line", { x1: 0, y1: -f * 0.45, x2: 0, y2: f * 0.45 }, v.poi);
      v.g.addEventListener("keydown", (e) => { if (e.key === "Enter" || e.key === " ") { this.select(id); e.preventDefault(); } });
      v.shown = null;
      this.views.set(id, v);
    }
    this.select(this.selected && this.views.has(this.selected) ? this.selected : null);
  }

  drawModule(m, now) {
    const v = this.views.get(m.id);
    if (!v) return;
    const { width: W, height: H } = this.cell.workspace;
    const at = positionOf(this.cell, m, now);
    const f = footprint(m, at);
    v.g.setAttribute("transform", `translate(${f.cx} ${this.sy(f.cy)})`);
    const s = cableStrip(m, f, W, H);
    v.strip.setAttribute("x", s.x0);
    v.strip.setAttribute("y", this.sy(s.y1));
    v.strip.setAttribute("width", Math.max(0, s.x1 - s.x0));
    v.strip.setAttribute("height", Math.max(0, s.y1 - s.y0));
    const vertical = m.cable === "south" || m.cable === "north";
    const cx = vertical ? (s.x0 + s.x1) / 2 : s.x0, cy = vertical ? s.y0 : (s.y0 + s.y1) / 2;
    v.cord.setAttribute("x1", cx);
    v.cord.setAttribute("y1", this.sy(cy));
    v.cord.setAttribute("x2", vertical ? cx : s.x1);
    v.cord.setAttribute("y2", this.sy(vertical ? s.y1 : cy));
    const shown = `${m.state}|${m.owner}|${this.conn.session && this.conn.session.id}`;
    if (shown !== v.shown) {
      v.shown = shown;
      if (v.g.dataset.state !== m.state) {
        this.stateLog.push([m.id, m.state]);
        if (this.stateLog.length > 4000) this.stateLog.splice(0, 2000);
      }
      v.g.dataset.state = m.state;
      v.g.setAttribute("class", `module state-${m.state}${this.selected === m.id ? " selected" : ""}${m.owner ? " owned" : ""}`);
      v.cable.setAttribute("class", `cable state-${m.state}`);
      v.stateText.textContent = m.state;
      const mineOwner = m.owner && this.conn.session && m.owner === this.conn.session.id;
      v.ownerText.textContent = m.owner ? `owner ${mineOwner ? "you" : short(m.owner, 5)}` : "";
      v.g.setAttribute("aria-label", `module ${m.id}, ${m.state}${m.owner ? `, owned by ${mineOwner ? "you" : m.owner}` : ""}`);
    }
    if (m.move && m.move.started != null && !this.cell.incident) this.drawRemaining(m, v, now);
    return at;
  }

  /** The committed and in-progress paths (redrawn when the cell changes). */
  drawPaths() {
    for (const m of this.cell.modules.values()) {
      const v = this.views.get(m.id);
      if (!v) continue;
      v.path.innerHTML = "";
      v.pathLabel.innerHTML = "";
      v.remaining = null;
      if (!m.move) continue;
      const pts = m.move.path.map((p) => `${p[0]},${this.sy(p[1])}`).join(" ");
      const moving = m.move.started != null;
      v.path.setAttribute("class", `path state-${moving ? "moving" : "committed"}`);
      el("polyline", { points: pts, class: moving ? "path-full" : "path-committed" }, v.path);
      if (moving) v.remaining = el("polyline", { points: pts, class: "path-remaining" }, v.path);
      for (const p of m.move.path.slice(1, -1)) el("circle", { cx: p[0], cy: this.sy(p[1]), r: this.fontSize * 0.22, class: "via" }, v.path);
      const end = m.move.path[m.move.path.length - 1];
      el("circle", { cx: end[0], cy: this.sy(end[1]), r: this.fontSize * 0.5, class: "goal" }, v.path);
      el("text", { x: end[0] + this.fontSize * 0.7, y: this.sy(end[1]) - this.fontSize * 0.5, class: "goal-label",
                   "font-size": this.fontSize * 0.65 }, v.pathLabel, `${m.id} ${m.move.id}`);
    }
    const q = this.layers.queued;
    q.innerHTML = "";
    this.layers.labels.querySelectorAll(".queued-label").forEach((e) => e.remove());
    for (const m of this.cell.modules.values()) {
      for (const entry of m.queue) {
        const r = this.cell.requests.get(entry.id);
        const to = (r && r.to) || (this.own.get(entry.id) || {}).to;
        if (!to) continue;
        const x = to[0], y = this.sy(to[1]), s = this.fontSize * 0.45;
        el("path", { d: `M ${x} ${y - s} L ${x + s} ${y} L ${x} ${y + s} L ${x - s} ${y} Z`, class: "queued-mark" }, q);
        el("text", { x: x + s * 1.4, y: y + s * 0.4, class: "queued-label", "font-size": this.fontSize * 0.6 }, this.layers.labels, `${entry.id} (${m.id})`);
      }
    }
  }

  drawRemaining(m, v, now) {
    if (!v.remaining) return;
    const path = m.move.path, elapsed = now - m.move.started;
    const here = positionAt(this.cell.profile, path, elapsed);
    const i = segmentIndexAt(this.cell.profile, path, elapsed);
    const rest = [here, ...path.slice(i + 1)];
    v.remaining.setAttribute("points", rest.map((p) => `${p[0]},${this.sy(p[1])}`).join(" "));
  }

  renderGhost() {
    const g = this.layers && this.layers.ghost;
    if (!g) return;
    g.innerHTML = "";
    const m = this.selected && this.cell.modules.get(this.selected);
    if (!m || !this.hover) return;
    const f = footprint(m, this.hover);
    const { width: W, height: H } = this.cell.workspace;
    const outside = f.x0 < 0 || f.y0 < 0 || f.x1 > W || f.y1 > H;
    el("rect", { x: f.x0, y: this.sy(f.y1), width: m.size[0], height: m.size[1], rx: 8,
                 class: outside ? "ghost-body outside" : "ghost-body" }, g);
    el("circle", { cx: this.hover[0], cy: this.sy(this.hover[1]), r: this.fontSize * 0.3, class: "ghost-poi" }, g);
    if (outside) el("text", { x: f.cx, y: this.sy(f.cy), "text-anchor": "middle", class: "ghost-text", "font-size": this.fontSize * 0.7 }, g, "outside");
  }

  // -- side panels -----------------------------------------------------------

  /** The page's own requests, newest first; rebuilt only when what they say changes. */
  renderOwn() {
    const list = this.q("[data-own]");
    const items = [...this.own.values()].sort((a, b) => (b.sentAt || 0) - (a.sentAt || 0)
      || Number(b.id.slice(1)) - Number(a.id.slice(1))).slice(0, 12);
    this.q("[data-own-empty]").hidden = items.length > 0;
    const now = this.clock.now();
    const prof = this.cell.profile;
    const rows = items.map((r) => {
      const queued = this.cell.modules.get(r.module)?.queue.find((q) => q.id === r.id);
      let detail = "";
      if (r.status === "queued") detail = `waits for: ${(queued && queued.waiting_for) || r.waiting_for || "its turn"}`;
      else if (r.status === "rejected") detail = `reason: ${r.reason || "rejected"}`;
      else if (r.status === "cancelled") detail = r.reason ? `cancelled: ${r.reason}` : "cancelled";
      else if (r.status === "committed") detail = r.move ? `planned as ${r.move}, waiting for its path to clear` : "planned";
      else if (r.status === "moving") detail = r.move ? `${r.move} under way` : "under way";
      else if (r.status === "done") detail = r.finished != null ? `done at t = ${fmt(r.finished, 2)} s${r.notified ? ", notified" : ""}` : "done";
      return { r, detail };
    });
    const sig = JSON.stringify(rows.map(({ r, detail }) => [r.id, r.status, detail, r.attributes]));
    if (sig !== list.dataset.sig) {
      list.dataset.sig = sig;
      list.innerHTML = "";
      for (const { r, detail } of rows) {
        const li = h("li", { class: `own status-${r.status}`, "data-own-request": r.id, "data-status": r.status },
          h("div", { class: "own-head" },
            h("span", { class: "rid" }, r.id),
            h("span", { class: "own-what" }, `${r.module} → ${pt(r.to)}`),
            h("span", { class: `badge status-${r.status}` }, r.status)),
          (r.attributes && r.attributes.length) ? h("div", { class: "own-attrs" }, r.attributes.join(" · ")) : null,
          detail ? h("div", { class: "own-detail" }, detail) : null);
        if (r.status === "moving") li.append(h("div", { class: "progress" }, h("div", { class: "bar", "data-progress": r.id })));
        if (r.status === "queued") {
          li.append(h("button", { class: "cancel", type: "button", "data-cancel": r.id, onclick: () => this.cancel(r.id) }, "cancel"));
        }
        list.append(li);
      }
    }
    for (const { r } of rows) {
      if (r.status !== "moving" || r.started == null || !r.path || !prof) continue;
      const bar = list.querySelector(`[data-progress="${r.id}"]`);
      const total = pathTime(prof, r.path);
      const frac = total > 0 ? Math.min(1, Math.max(0, (now - r.started) / total)) : 1;
      if (bar) bar.style.width = `${(frac * 100).toFixed(1)}%`;
    }
  }

  /** One row a module: state, position, owner, and its queue with what each request waits for. */
  renderModulesList() {
    const list = this.q("[data-module-list]");
    if (!list || !this.cell.loaded) return;
    const me = this.conn.session && this.conn.session.id;
    const now = this.clock.now();
    if (list.dataset.sig !== this.cell.order.join(",")) {
      list.dataset.sig = this.cell.order.join(",");
      list.innerHTML = "";
      this.rows = new Map();
      for (const id of this.cell.order) {
        const row = {
          dot: h("span", { class: "dot" }), badge: h("span", { class: "badge" }), at: h("span", { class: "mod-at" }),
          owner: h("span", { class: "mod-owner" }), queue: h("ul", { class: "queue" }),
        };
        row.li = h("li", { class: "mod-row", "data-module-row": id },
          h("button", { class: "mod-pick", type: "button", title: `select ${id}`,
                        onclick: () => this.select(this.selected === id ? null : id) }, row.dot, h("span", { class: "mod-id" }, id)),
          row.badge, row.at, row.owner, row.queue);
        list.append(row.li);
        this.rows.set(id, row);
      }
    }
    for (const id of this.cell.order) {
      const m = this.cell.modules.get(id), row = this.rows.get(id);
      row.li.classList.toggle("selected", this.selected === id);
      row.dot.className = `dot state-${m.state}`;
      row.badge.className = `badge state-${m.state}`;
      row.badge.textContent = m.state;
      row.at.textContent = pt(positionOf(this.cell, m, now));
      row.owner.textContent = m.owner ? `owner ${m.owner === me ? "you" : short(m.owner)}` : "";
      row.owner.title = m.owner || "";
      const sig = JSON.stringify([me, m.queue]);
      if (row.queue.dataset.sig === sig) continue;
      row.queue.dataset.sig = sig;
      row.queue.innerHTML = "";
      for (const q of m.queue) {
        const mine = q.session === me;
        const r = this.cell.requests.get(q.id);
        const to = (r && r.to) || (this.own.get(q.id) || {}).to;
        row.queue.append(h("li", { "data-queued": q.id },
          h("span", { class: "rid" }, q.id),
          h("span", { class: "who", title: q.session }, mine ? "you" : short(q.session)),
          to ? h("span", { class: "to" }, `→ ${pt(to)}`) : null,
          h("span", { class: "why" }, `waits for: ${q.waiting_for || "its turn"}`),
          mine ? h("button", { class: "cancel", type: "button", "data-cancel": q.id, onclick: () => this.cancel(q.id) }, "cancel") : null));
      }
    }
  }

  renderStatus() {
    const c = this.cell;
    const ban = this.q("[data-incident]");
    if (c.incident) {
      ban.hidden = false;
      this.q("[data-incident-reason]").textContent = c.incident.reason;
      this.q("[data-incident-time]").textContent = `t = ${fmt(c.incident.t, 3)} s`;
    } else ban.hidden = true;
    document.body.classList.toggle("halted", !!c.incident);
    const s = c.stats;
    const ms = (x) => (x && x.count ? `${fmt(x.p50_ms, 2)} / ${fmt(x.p99_ms, 2)} / ${fmt(x.max_ms, 2)}` : "–");
    this.q("[data-stat=cycles]").textContent = s ? s.cycles.toLocaleString("en") : "–";
    this.q("[data-stat=lateness]").textContent = s ? ms(s.tick_lateness) : "–";
    this.q("[data-stat=decision]").textContent = s ? ms(s.decision_time) : "–";
    this.q("[data-stat=sessions]").textContent = String(c.sessions ?? "–");
    this.q("[data-stat=seq]").textContent = String(c.seq);
    this.q("[data-stat=clock]").textContent = `${fmt(this.clock.now(), 1)} s`;
    const counts = Object.fromEntries(STATES.map((st) => [st, 0]));
    for (const m of c.modules.values()) counts[m.state] = (counts[m.state] || 0) + 1;
    for (const st of STATES) this.q(`[data-count=${st}]`).textContent = String(counts[st]);
  }

  // -- the timeline ----------------------------------------------------------

  renderTimeline(now) {
    const svg = this.timelineSvg;
    const width = Math.max(300, Math.round(svg.getBoundingClientRect().width) || 800);
    const rows = this.cell.order;
    const rowH = 22, top = 8, left = 46, right = 12, axis = 22;
    const height = top + rows.length * rowH + axis;
    svg.setAttribute("viewBox", `0 0 ${width} ${height}`);
    svg.setAttribute("height", height);
    svg.innerHTML = "";
    const span = TIMELINE_SPAN, ahead = TIMELINE_AHEAD;
    const t0 = now - span, t1 = now + ahead;
    const x = (t) => left + (t - t0) / (t1 - t0) * (width - left - right);
    for (let i = 0; i < rows.length; i++) {
      const y = top + i * rowH;
      el("rect", { x: left, y, width: width - left - right, height: rowH, class: i % 2 ? "tl-row odd" : "tl-row" }, svg);
      el("text", { x: left - 8, y: y + rowH * 0.68, "text-anchor": "end", class: "tl-label" }, svg, rows[i]);
    }
    for (let k = Math.ceil(t0 / 5) * 5; k <= t1; k += 5) {   // the daemon's clock, scrolling by
      el("line", { x1: x(k), y1: top, x2: x(k), y2: top + rows.length * rowH, class: "tl-tick" }, svg);
      if (Math.abs(x(k) - x(now)) > 30) el("text", { x: x(k), y: height - 6, "text-anchor": "middle", class: "tl-axis" }, svg, `${fmt(k, 0)} s`);
    }
    const me = this.conn.session && this.conn.session.id;
    const rowOf = new Map(rows.map((id, i) => [id, i]));
    const prof = this.cell.profile;
    for (const mv of this.cell.moves.values()) {
      const i = rowOf.get(mv.module);
      if (i === undefined) continue;
      const y = top + i * rowH + 3, hh = rowH - 6;
      const startGuess = mv.start != null ? mv.start : (mv.predictedStart ?? now);
      const end = mv.end != null ? mv.end : (mv.start != null && prof ? mv.start + pathTime(prof, mv.path) : (mv.predictedFinish ?? now));
      if (end < t0 || mv.commit > t1) continue;
      const r = this.cell.requests.get(mv.request);
      const mine = r && r.process === me;
      if (mv.commit != null && (mv.start == null || mv.start > mv.commit + 1e-3)) {
        const wEnd = Math.min(t1, mv.start != null ? mv.start : Math.max(now, startGuess));
        el("rect", { x: x(Math.max(mv.commit, t0)), y: y + hh * 0.3, width: Math.max(1, x(wEnd) - x(Math.max(mv.commit, t0))),
                     height: hh * 0.4, class: "tl-wait" }, svg);
      }
      if (mv.start == null) continue;
      const cls = ["tl-move", mv.end == null ? "running" : "done", mv.displaced ? "displaced" : "", mine ? "mine" : "", mv.halted ? "halted" : ""].join(" ");
      const xs = x(Math.max(mv.start, t0)), xe = x(Math.min(end, t1));
      el("rect", { x: xs, y, width: Math.max(1.5, xe - xs), height: hh, rx: 3, class: cls, "data-move": mv.id }, svg);
      if (xe - xs > 34) el("text", { x: xs + 4, y: y + hh * 0.72, class: "tl-text" }, svg, mv.displaced ? `${mv.id} ⇠${mv.request}` : mv.id);
    }
    el("line", { x1: x(now), y1: top - 4, x2: x(now), y2: top + rows.length * rowH + 2, class: "tl-now" }, svg);
    el("text", { x: x(now), y: height - 6, "text-anchor": "middle", class: "tl-axis now" }, svg, "now");
  }

  // -- the loop --------------------------------------------------------------

  changed() { this.dirty = true; }

  frame() {
    requestAnimationFrame(() => this.frame());
    if (!this.cell.loaded) return;
    this.layout();
    const now = this.clock.now();
    if (this.dirty) {
      this.dirty = false;
      this.drawPaths();
      this.renderModulesList();
      this.renderStatus();
      this.renderOwn();
      this.lastList = performance.now();
    }
    for (const m of this.cell.modules.values()) this.drawModule(m, now);
    const t = performance.now();
    if (t - this.lastTimeline > 200) {
      this.lastTimeline = t;
      this.renderTimeline(now);
      if (t - (this.lastList || 0) > 250) {   // positions in the list, progress bars, the clock
        this.lastList = t;
        this.renderModulesList();
        this.renderOwn();
        this.renderStatus();
      }
    }
  }

  async periodic() {
    if (!this.conn.live) return;
    try {
      await this.conn.refreshState();
      this.cell.prune(this.clock.now());
    } catch { /* the socket's close says so */ }
  }
}

// ----------------------------------------------------------------------------
// Boot, and a small hook for tests and the curious (window.tetherDisplay).

function boot() {
  const root = document.querySelector("[data-display]");
  if (!root) return null;
  const d = new Display(root);
  d.sessionChanged();
  window.tetherDisplay = {
    display: d,
    kinematics: { Profile, positionAt, pathTime, segmentIndexAt },
    position: (id) => { const m = d.cell.modules.get(id); return m ? positionOf(d.cell, m, d.clock.now()) : null; },
    now: () => d.clock.now(),
    get session() { return d.conn.session; },
    get debug() { return { ...d.conn.debug, lastSeq: d.conn.lastSeq, live: d.conn.live, stateLog: d.stateLog }; },
    drop: (hold = false) => d.conn.drop(hold),
    release: () => d.conn.release(),
  };
  d.conn.start();
  return d;
}

boot();
