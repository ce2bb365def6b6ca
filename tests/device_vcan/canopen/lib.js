'use strict';
// Helpers of the node-canopen master tests: the CAN channel (can_relay.py on vcan0), the master
// (a node-canopen Device), inclino-device processes and waiting for frames.
//
// Every wait is for an event (a frame, a process line, a heartbeat) with a generous overall
// timeout; a check that something does NOT happen is bounded by the device's own heartbeats,
// never by a fixed sleep. Failure messages say what was expected and what came.
//
// Sources: CiA 301 v4.2.0 (predefined connection set: NMT 0x000, SYNC 0x080, EMCY 0x080+n,
// TPDO1 0x180+n, SDO 0x600+n / 0x580+n, heartbeat 0x700+n; NMT states 0x00 boot-up, 0x04
// stopped, 0x05 operational, 0x7F pre-operational), CiA 305 v3.0.0 (LSS 0x7E5 / 0x7E4),
// node-canopen 6.2.1 (source/device.js, source/eds.js, source/protocol/*.js), README.md of this
// repository (Tilt frame and its CRC-8/SAE-J1850).

const { spawn, execFileSync } = require('node:child_process');
const EventEmitter = require('node:events');
const fs = require('node:fs');
const os = require('node:os');
const path = require('node:path');
const readline = require('node:readline');

let canopen;
try {
  canopen = require('canopen');
} catch (e) {
  throw new Error(`cannot load the npm package canopen (${e.message}); scripts/test installs it ` +
    `with npm ci into <build>/canopen-npm (NODE_PATH=${process.env.NODE_PATH || '(unset)'})`);
}

function env(name) {
  const v = process.env[name];
  if (!v) throw new Error(`${name} is not set (the CTest registration sets it)`);
  return v;
}

const BIN = env('INCLINO_BIN_DIR');
const DEVICE = path.join(BIN, 'inclino-device');
const GATEWAY = path.join(BIN, 'inclino-gateway');
const PYTHON = '/usr/bin/python3'; // Debian's, with python-can
const IFACE = process.env.INCLINO_CANOPEN_IFACE || 'vcan0';
// Room for the emulated VM: node-canopen's defaults (30 ms SDO, 20 ms LSS) are for real hardware.
const SDO_TIMEOUT_MS = Number(process.env.INCLINO_SDO_TIMEOUT_MS || 1000);
const LSS_TIMEOUT_MS = Number(process.env.INCLINO_LSS_TIMEOUT_MS || 1000);
const MASTER_ID = 0x7f;

const hex = (v, w = 2) => '0x' + v.toString(16).toUpperCase().padStart(w, '0');
const frameText = (f) => `${f.dir === 'tx' ? '>' : '<'}${f.id.toString(16).padStart(3, '0')}#` +
  (f.data.length ? f.data.toString('hex') : '');

/** Counts per COB-ID and the last data of the service frames, for failure messages. */
function summarize(frames) {
  if (frames.length === 0) return 'no frames at all';
  const byId = new Map();
  for (const f of frames) {
    const key = (f.dir === 'tx' ? 'sent ' : '') + hex(f.id, 3);
    const e = byId.get(key) || { n: 0, last: [] };
    e.n += 1;
    const service = f.id < 0x180 || (f.id >= 0x580 && f.id < 0x680) || f.id >= 0x700;
    if (service) e.last = [...e.last, f.data.toString('hex') || '(empty)'].slice(-8);
    byId.set(key, e);
  }
  return [...byId.entries()].map(([k, e]) =>
    `${k} x${e.n}${e.last.length ? ' [' + e.last.join(' ') + ']' : ''}`).join(', ');
}

/** The CAN channel: can_relay.py on IFACE, with a log of every frame received and sent. */
class Bus extends EventEmitter {
  static async open(iface = IFACE) {
    const bus = new Bus();
    bus.log = [];
    bus.waiters = new Set();
    bus.stderr = '';
    bus.relay = spawn(PYTHON, [path.join(__dirname, 'can_relay.py'), iface],
      { stdio: ['pipe', 'pipe', 'pipe'] });
    bus.relay.stderr.on('data', (d) => { bus.stderr += d; });
    bus.exited = new Promise((resolve) => bus.relay.on('exit', (code) => resolve(code)));
    const lines = readline.createInterface({ input: bus.relay.stdout });
    const ready = new Promise((resolve, reject) => {
      // python-can's import alone takes seconds in the emulated VM: a generous overall timeout.
      const timer = setTimeout(() => reject(new Error(
        `can_relay.py on ${iface} did not print "ready" within 120 s: ${bus.stderr}`)), 120000);
      bus.exited.then((code) => {
        clearTimeout(timer);
        reject(new Error(`can_relay.py on ${iface} exited with ${code}: ${bus.stderr}`));
      });
      lines.on('line', (line) => {
        if (line === 'ready') {
          clearTimeout(timer);
          resolve();
          return;
        }
        const [id, data, t] = line.split(' ');
        bus._push({
          dir: 'rx', id: parseInt(id, 16), t: Number(t),
          data: data === '-' ? Buffer.alloc(0) : Buffer.from(data, 'hex'),
        });
      });
    });
    try {
      await ready;
    } catch (e) {
      bus.relay.kill('SIGKILL'); // a relay left behind would hold this process (and the test) open
      throw e;
    }
    return bus;
  }

  _push(frame) {
    frame.seq = this.log.length;
    this.log.push(frame);
    if (frame.dir === 'rx') this.emit('frame', frame);
    for (const w of [...this.waiters]) w(frame);
  }

  /** Sends one frame ({id, data}) through the relay. */
  send({ id, data }) {
    const buf = data || Buffer.alloc(0);
    this.relay.stdin.write(`${id.toString(16)} ${buf.length ? buf.toString('hex') : '-'}\n`);
    this._push({ dir: 'tx', id, data: Buffer.from(buf), t: Date.now() / 1000 });
  }

  /** Tells can_relay.py how many LSS slaves can answer at most (ends its merge window early). */
  setLssSlaves(n) {
    this.relay.stdin.write(`lss-slaves ${n}\n`);
  }

  /** The position in the log from which a later wait looks. */
  mark() {
    return this.log.length;
  }

  /** Received frames from position `since` (to `until`) that match `pred`. */
  received(pred, since = 0, until = this.log.length) {
    return this.log.slice(since, until).filter((f) => f.dir === 'rx' && pred(f));
  }

  /**
   * The first received frame at or after position `since` that matches `pred`; rejects after
   * `timeoutMs` with `what` and a summary of the frames seen since `since` (or `explain(frames)`).
   */
  waitFor(pred, { since = this.log.length, timeoutMs = 10000, what = 'a frame', explain } = {}) {
    const found = this.log.slice(since).find((f) => f.dir === 'rx' && pred(f));
    if (found) return Promise.resolve(found);
    return new Promise((resolve, reject) => {
      const done = () => {
        clearTimeout(timer);
        this.waiters.delete(waiter);
      };
      const waiter = (f) => {
        if (f.dir === 'rx' && pred(f)) {
          done();
          resolve(f);
        }
      };
      const timer = setTimeout(() => {
        done();
        const seen = this.log.slice(since);
        reject(new Error(`expected ${what} within ${timeoutMs} ms; ` +
          (explain ? explain(seen) : `came: ${summarize(seen)}`)));
      }, timeoutMs);
      this.waiters.add(waiter);
    });
  }

  async close() {
    if (this.relay.exitCode === null) {
      this.relay.stdin.end();
      const timer = setTimeout(() => this.relay.kill('SIGKILL'), 5000);
      await this.exited;
      clearTimeout(timer);
    }
    for (const line of this.stderr.trim().split('\n').filter(Boolean)) console.log(`# ${line}`);
  }
}

/** The CANopen master: a node-canopen Device (id 0x7F) on `bus`. */
class Master {
  constructor(bus) {
    this.bus = bus;
    // LSS master requests are methods of Lss; the slave part (enableLss) is not wanted here.
    this.device = new canopen.Device({ id: MASTER_ID, enableLss: false });
    this.device.on('message', (m) => bus.send(m));
    this.onFrame = (f) => this.device.receive({ id: f.id, data: f.data });
    bus.on('frame', this.onFrame);
  }

  /** Starts the master and puts itself in operational (node-canopen's PDO module runs there). */
  start() {
    this.device.start();
    this.device.nmt.startNode(); // no node-ID: the master's own state only
  }

  /**
   * After a broadcast NMT command node-canopen has applied the command to the master itself
   * too (and a reset restarts it asynchronously): bring the master back to operational.
   */
  async restore() {
    await new Promise((r) => setImmediate(r));
    await new Promise((r) => setImmediate(r));
    if (this.device.nmt.state !== canopen.NmtState.OPERATIONAL) this.device.nmt.startNode();
  }

  /** The SDO client of the predefined connection set for `node` (0x600+n / 0x580+n). */
  addServer(node) {
    this.device.eds.addSdoClientParameter(node, 0x600 + node, 0x580 + node);
  }

  upload(node, index, subIndex, dataType) {
    return this.device.sdo.upload({ serverId: node, index, subIndex, dataType, timeout: SDO_TIMEOUT_MS });
  }

  download(node, index, subIndex, data, dataType) {
    return this.device.sdo.download({
      serverId: node, index, subIndex, data, dataType, timeout: SDO_TIMEOUT_MS,
    });
  }

  stop() {
    this.device.stop();
    this.bus.off('frame', this.onFrame);
  }
}

/** A readable SDO error: "abort 0x06010002 (Attempt to write a read only object [0x1800.2])". */
function sdoErrorText(e) {
  if (e && typeof e.code === 'number') return `abort ${hex(e.code >>> 0, 8)} (${e.message})`;
  return String(e && e.message ? e.message : e);
}

/** Runs `p`; fails with "<what>: <abort or timeout>" instead of node-canopen's bare error. */
async function sdo(what, p) {
  try {
    return await p;
  } catch (e) {
    throw new Error(`${what} failed: ${sdoErrorText(e)}`);
  }
}

/** `promise`, or a rejection with `message()` after `ms` (the timer does not hold the process). */
function within(promise, ms, message) {
  let timer;
  const timeout = new Promise((_, reject) => {
    timer = setTimeout(() => reject(new Error(message())), ms);
    timer.unref();
  });
  return Promise.race([promise, timeout]).finally(() => clearTimeout(timer));
}

const tmpRoot = fs.mkdtempSync(path.join(os.tmpdir(), 'inclino-canopen-'));

/** An inclino-device process (sim sensor) with its own store in a fresh folder. */
class Inclino {
  constructor({ node = 5, seed = 3, pitch = 20, roll = -10, serial, extra = [], storeText } = {}) {
    this.node = node;
    this.dir = fs.mkdtempSync(path.join(tmpRoot, `dev-${node}-`));
    this.store = path.join(this.dir, 's.store');
    if (storeText !== undefined) fs.writeFileSync(this.store, storeText);
    this.args = ['--can', IFACE, '--node', String(node), '--sensor', 'sim', '--sim-seed', String(seed),
      '--sim-pitch', String(pitch), '--sim-roll', String(roll), '--store', this.store,
      ...(serial !== undefined ? ['--serial', String(serial)] : []), ...extra];
    this.stderr = '';
    this.proc = null;
  }

  get command() {
    return `inclino-device ${this.args.join(' ')}`;
  }

  /** "running" or "exited with CODE; stderr: ..." for failure messages. */
  status() {
    if (!this.proc) return 'not started';
    if (this.proc.exitCode === null && this.proc.signalCode === null) return 'running';
    return `exited with ${this.proc.exitCode ?? this.proc.signalCode}; stderr: ${this.stderr.trim()}`;
  }

  /** Resolves with `promise`, or rejects when the process exits first. */
  _unlessExit(promise, what) {
    return new Promise((resolve, reject) => {
      const onExit = () => reject(new Error(`${this.command} exited before ${what}: ${this.status()}`));
      if (this.proc.exitCode !== null || this.proc.signalCode !== null) onExit();
      this.proc.once('exit', onExit);
      promise.then((v) => {
        this.proc.off('exit', onExit);
        resolve(v);
      }, (e) => {
        this.proc.off('exit', onExit);
        reject(e);
      });
    });
  }

  /**
   * Starts the process. With a node-ID, resolves with its boot-up frame (0x700+n, [0x00]);
   * `--node unconfigured` sends none (CiA 305), so then it resolves once the device logs that it
   * runs (or after 20 s if it says nothing, the process still alive).
   */
  async start(bus, { bootUp = true } = {}) {
    const since = bus.mark();
    this.proc = spawn(DEVICE, this.args, { stdio: ['ignore', 'ignore', 'pipe'] });
    this.exited = new Promise((resolve) => this.proc.on('exit', (code, sig) => resolve(code ?? sig)));
    this.proc.stderr.on('data', (d) => {
      this.stderr += d;
      this.proc.emit('log');
    });
    if (bootUp) {
      const id = 0x700 + this.node;
      return this._unlessExit(bus.waitFor((f) => f.id === id && f.data.length === 1 && f.data[0] === 0,
        { since, timeoutMs: 15000, what: `the boot-up ${hex(id, 3)} [00] of ${this.command}` }),
      'its boot-up');
    }
    const running = new Promise((resolve) => {
      const timer = setTimeout(resolve, 20000);
      const check = () => {
        if (/running/.test(this.stderr)) {
          clearTimeout(timer);
          this.proc.off('log', check);
          resolve();
        }
      };
      this.proc.on('log', check);
      check();
    });
    return this._unlessExit(running, 'it ran');
  }

  /** SIGTERM, then waits for the exit (SIGKILL after 10 s); the exit status. */
  async stop() {
    if (!this.proc) return null;
    if (this.proc.exitCode === null && this.proc.signalCode === null) {
      this.proc.kill('SIGTERM');
      const timer = setTimeout(() => this.proc.kill('SIGKILL'), 10000);
      await this.exited;
      clearTimeout(timer);
    }
    return this.proc.exitCode;
  }
}

/** Writes the EDS of node `node` with `inclino-gateway eds --node N --out FILE`; the file. */
function writeEds(node) {
  const file = path.join(fs.mkdtempSync(path.join(tmpRoot, 'eds-')), `node${node}.eds`);
  execFileSync(GATEWAY, ['eds', '--node', String(node), '--out', file], { stdio: ['ignore', 'ignore', 'pipe'] });
  return file;
}

/** The raw DefaultValue text of [INDEX] or [INDEXsubS] in an EDS file (for failure messages). */
function edsDefaultText(file, index, sub) {
  const section = sub === undefined ? index.toString(16).toUpperCase().padStart(4, '0')
    : `${index.toString(16).toUpperCase().padStart(4, '0')}sub${sub.toString(16).toUpperCase()}`;
  const text = fs.readFileSync(file, 'utf8');
  const m = new RegExp(`^\\[${section}\\]\\s*$([\\s\\S]*?)(?=^\\[|(?![\\s\\S]))`, 'mi').exec(text);
  if (!m) return `(no [${section}] section)`;
  const d = /^DefaultValue=(.*)$/m.exec(m[1]);
  return d ? d[1].trim() : `(no DefaultValue in [${section}])`;
}

/** CRC-8/SAE-J1850 (poly 0x1D, init 0xFF, xorout 0xFF) over the ID (low byte first) and bytes 0..6. */
function tiltCrc(canId, data) {
  let crc = 0xff;
  for (const b of [canId & 0xff, canId >> 8, ...data.subarray(0, 7)]) {
    crc ^= b;
    for (let i = 0; i < 8; i++) crc = crc & 0x80 ? ((crc << 1) ^ 0x1d) & 0xff : (crc << 1) & 0xff;
  }
  return crc ^ 0xff;
}

const isHeartbeat = (node) => (f) => f.id === 0x700 + node && f.data.length === 1;
const stateName = (s) => ({ 0x00: 'boot-up', 0x04: 'stopped', 0x05: 'operational', 0x7f: 'pre-operational' })[s]
  ?? 'unknown';
const stateText = (s) => `${hex(s)} (${stateName(s)})`;

/** Explains a missing heartbeat: the states node `node` sent in `frames`. */
const heartbeatsSeen = (node) => (frames) => {
  const hb = frames.filter((f) => f.dir === 'rx' && isHeartbeat(node)(f)).map((f) => hex(f.data[0]));
  return `heartbeats of node ${node} since: ${hb.length ? hb.join(' ') : 'none'}`;
};

/** The first heartbeat of `node` with `state` at or after `since`. */
function heartbeat(bus, node, state, since, why, timeoutMs = 10000) {
  return bus.waitFor((f) => isHeartbeat(node)(f) && f.data[0] === state, {
    since, timeoutMs, explain: heartbeatsSeen(node),
    what: `${why}: heartbeat ${stateText(state)} from node ${node} (${hex(0x700 + node, 3)})`,
  });
}

/** The `count`-th heartbeat of `node` after position `after` (any state): a bus-time clock. */
function laterHeartbeats(bus, node, after, count, why) {
  let n = 0;
  return bus.waitFor((f) => isHeartbeat(node)(f) && ++n === count, {
    since: after + 1, timeoutMs: 10000 * count, explain: heartbeatsSeen(node),
    what: `${why}: ${count} more heartbeats from node ${node}`,
  });
}

module.exports = {
  canopen, Bus, Master, within, Inclino, writeEds, edsDefaultText, tiltCrc, sdo, sdoErrorText, summarize,
  heartbeat, laterHeartbeats, isHeartbeat, stateText, hex, frameText, SDO_TIMEOUT_MS, LSS_TIMEOUT_MS,
};
