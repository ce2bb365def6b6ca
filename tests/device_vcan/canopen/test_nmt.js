'use strict';
// 3. node-canopen's NMT master drives every NMT command, addressed (node 5, node 6 must not
// react) and broadcast (node-ID 0, both react), and checks the heartbeat states, that TPDOs
// flow only in operational, and that SDO is refused or unanswered in stopped.
//
// Sources: CiA 301 v4.2.0 7.2.8.3.1 (NMT module control: COB-ID 0x000, [command, node-ID],
// 0x01 start, 0x02 stop, 0x80 enter pre-operational, 0x81 reset node, 0x82 reset communication,
// node-ID 0 = all nodes), 7.2.8.3.2.2 (heartbeat: 0x00 boot-up, 0x04 stopped, 0x05 operational,
// 0x7F pre-operational), 7.3.2.2 (NMT slave state machine: after initialisation the node sends
// boot-up and enters pre-operational; PDO only in operational; SDO in pre-operational and
// operational; in stopped only NMT and heartbeat), 7.5.2.32 (0x1017 producer heartbeat time, reset
// to its power-on value by reset communication); CiA 302-2 (0x1F80 NMT startup, bit 2: 0 = the
// node enters operational by itself after boot-up, 1 = it waits in pre-operational; without
// 0x1F80 the CiA 301 rule, pre-operational); node-canopen 6.2.1 source/protocol/nmt.js.

const { describe, it, before, after } = require('node:test');
const assert = require('node:assert/strict');
const lib = require('./lib');

const { DataType } = lib.canopen;
const A = 5; // the addressed node
const B = 6; // the other node
const FAST_HB_MS = 100;

describe('NMT from node-canopen: states, heartbeat, TPDO and SDO per state', () => {
  let bus;
  let master;
  const devs = {};
  const boot = {}; // boot-up frame and the first heartbeat after it, per node
  const startup = {}; // the state each node must enter after a boot-up (0x1F80 bit 2)

  const tiltOf = (node) => (f) => f.id === 0x180 + node;
  const lastState = (node, until) => {
    const hb = bus.received(lib.isHeartbeat(node), 0, until);
    return hb.length ? hb[hb.length - 1].data[0] : undefined;
  };
  const nmt = (method, node) => {
    const since = bus.mark();
    master.device.nmt[method](node);
    return since;
  };
  const fastHeartbeat = (node) => lib.sdo(`download 0x1017 = ${FAST_HB_MS} ms to node ${node}`,
    master.download(node, 0x1017, 0, FAST_HB_MS, DataType.UNSIGNED16));

  /** No Tilt from `node` from heartbeat `hb` until two heartbeats later. */
  async function noTilt(node, hb, why) {
    const end = await lib.laterHeartbeats(bus, node, hb.seq, 2, why);
    const tilts = bus.received(tiltOf(node), hb.seq, end.seq);
    assert.equal(tilts.length, 0, `${why}: expected no Tilt ${lib.hex(0x180 + node, 3)} from node ` +
      `${node} over its next 2 heartbeats, came ${tilts.length}`);
  }

  /** A Tilt from `node` after heartbeat `hb`. */
  const tilt = (node, hb, why) => bus.waitFor(tiltOf(node), {
    since: hb.seq, timeoutMs: 5000, what: `${why}: a Tilt ${lib.hex(0x180 + node, 3)} from node ${node}`,
  });

  /** The other node's next two heartbeats after `frame` still carry `state`. */
  async function unchanged(node, state, frame, why) {
    const end = await lib.laterHeartbeats(bus, node, frame.seq, 2, why);
    const states = bus.received(lib.isHeartbeat(node), frame.seq + 1, end.seq + 1).map((f) => f.data[0]);
    assert.ok(states.every((s) => s === state), `${why}: node ${node} was not addressed and must stay ` +
      `${lib.stateText(state)}, its heartbeats: ${states.map((s) => lib.hex(s)).join(' ')}`);
  }

  /** An SDO upload of 0x1000 in stopped must not be answered with data. */
  async function sdoRefused(node, why) {
    try {
      const v = await master.upload(node, 0x1000, 0, DataType.UNSIGNED32);
      assert.fail(`${why}: node ${node} answered the SDO upload of 0x1000 in stopped with ${lib.hex(v, 8)}`);
    } catch (e) {
      if (e instanceof assert.AssertionError) throw e;
      // A timeout (unanswered, as CiA 301 specifies) or an abort (refused) are both accepted.
    }
  }

  /** The state after boot-up that 0x1F80 (read over SDO) asks for; pre-operational without it. */
  async function startupState(node) {
    try {
      const v = await master.upload(node, 0x1f80, 0, DataType.UNSIGNED32);
      return v & 0x04 ? 0x7f : 0x05;
    } catch (e) {
      if (e.code === 0x06020000) return 0x7f;
      throw new Error(`upload 0x1F80 (NMT startup) from node ${node} failed: ${lib.sdoErrorText(e)}`);
    }
  }

  /** The boot-up of `node` after `since`, then its first heartbeat in the 0x1F80 start-up state. */
  async function bootsToStartupState(node, since, why) {
    const up = await bus.waitFor((f) => lib.isHeartbeat(node)(f) && f.data[0] === 0x00, {
      since, timeoutMs: 15000, explain: (fr) => `${lib.summarize(fr)}; device ${devs[node].status()}`,
      what: `${why}: the boot-up ${lib.hex(0x700 + node, 3)} [00] of node ${node}`,
    });
    const hb = await lib.laterHeartbeats(bus, node, up.seq, 1, why);
    assert.equal(hb.data[0], startup[node], `${why}: after boot-up node ${node} must enter the ` +
      `start-up state of 0x1F80: expected heartbeat ${lib.stateText(startup[node])}, came ${lib.stateText(hb.data[0])}`);
    if (startup[node] === 0x7f) await noTilt(node, hb, `node ${node} pre-operational after boot-up (${why})`);
    else await tilt(node, hb, `node ${node} operational by itself after boot-up (${why})`);
    return hb;
  }

  before(async () => {
    bus = await lib.Bus.open();
    master = new lib.Master(bus);
    master.addServer(A);
    master.addServer(B);
    master.start();
    for (const [node, seed] of [[A, 3], [B, 4]]) {
      devs[node] = new lib.Inclino({ node, seed });
      const up = await devs[node].start(bus);
      boot[node] = { up };
    }
    for (const node of [A, B]) {
      boot[node].hb = await lib.laterHeartbeats(bus, node, boot[node].up.seq, 1, 'first heartbeat after boot-up');
    }
    for (const node of [A, B]) startup[node] = await startupState(node);
    for (const node of [A, B]) await fastHeartbeat(node);
  });

  after(async () => {
    if (master) master.stop();
    for (const d of Object.values(devs)) await d.stop();
    if (bus) await bus.close();
  });

  it('power-on: boot-up 0x00, then the 0x1F80 start-up state (no TPDO if pre-operational)', () => {
    for (const node of [A, B]) {
      const { up, hb } = boot[node];
      assert.equal(hb.data[0], startup[node], `after power-on boot-up node ${node} must enter the ` +
        `start-up state of 0x1F80: expected heartbeat ${lib.stateText(startup[node])}, came ` +
        `${lib.stateText(hb.data[0])}`);
      if (startup[node] !== 0x7f) continue;
      const tilts = bus.received(tiltOf(node), up.seq, hb.seq);
      assert.equal(tilts.length, 0, `node ${node} sent ${tilts.length} Tilt frames between boot-up and ` +
        'its first heartbeat, in pre-operational');
    }
  });

  it('addressed start (0x01): operational 0x05, Tilt flows; the other node unchanged', async () => {
    const before6 = lastState(B);
    const since = nmt('startNode', A);
    const hb = await lib.heartbeat(bus, A, 0x05, since, `after NMT start to node ${A}`);
    await tilt(A, hb, `after NMT start to node ${A}`);
    await unchanged(B, before6, hb, `NMT start addressed to node ${A}`);
  });

  it('addressed stop (0x02): stopped 0x04, no Tilt, SDO unanswered; the other node unchanged', async () => {
    const before6 = lastState(B);
    const since = nmt('stopNode', A);
    const hb = await lib.heartbeat(bus, A, 0x04, since, `after NMT stop to node ${A}`);
    await noTilt(A, hb, `node ${A} in stopped`);
    await sdoRefused(A, `node ${A} in stopped`);
    await unchanged(B, before6, hb, `NMT stop addressed to node ${A}`);
  });

  it('addressed enter pre-operational (0x80): 0x7F, no Tilt, SDO answers', async () => {
    const before6 = lastState(B);
    const since = nmt('enterPreOperational', A);
    const hb = await lib.heartbeat(bus, A, 0x7f, since, `after NMT enter pre-operational to node ${A}`);
    await noTilt(A, hb, `node ${A} in pre-operational`);
    const v = await lib.sdo(`upload 0x1000 from node ${A} in pre-operational`,
      master.upload(A, 0x1000, 0, DataType.UNSIGNED32));
    assert.equal(v, 0x19a, `0x1000 in pre-operational: read ${lib.hex(v, 8)}`);
    await unchanged(B, before6, hb, `NMT enter pre-operational addressed to node ${A}`);
  });

  for (const [method, code, name] of [['resetCommunication', 0x82, 'reset communication'],
    ['resetNode', 0x81, 'reset node']]) {
    it(`addressed ${name} (${lib.hex(code)}): boot-up 0x00, then the start-up state; the other node unchanged`, async () => {
      const started = await lib.heartbeat(bus, A, 0x05, nmt('startNode', A), `NMT start to node ${A} before ${name}`);
      await tilt(A, started, `after NMT start to node ${A}`);
      const before6 = lastState(B);
      const since = nmt(method, A);
      const hb = await bootsToStartupState(A, since, `after NMT ${name} to node ${A}`);
      await fastHeartbeat(A);
      await unchanged(B, before6, hb, `NMT ${name} addressed to node ${A}`);
    });
  }

  it('broadcast start (0x01, node-ID 0): both operational 0x05, Tilt from both', async () => {
    const since = nmt('startNode', 0);
    await master.restore();
    for (const node of [A, B]) {
      const hb = await lib.heartbeat(bus, node, 0x05, since, 'after broadcast NMT start');
      await tilt(node, hb, 'after broadcast NMT start');
    }
  });

  it('broadcast stop (0x02, node-ID 0): both stopped 0x04, no Tilt, SDO unanswered', async () => {
    const since = nmt('stopNode', 0);
    await master.restore();
    for (const node of [A, B]) {
      const hb = await lib.heartbeat(bus, node, 0x04, since, 'after broadcast NMT stop');
      await noTilt(node, hb, `node ${node} in stopped after broadcast`);
    }
    await sdoRefused(A, `node ${A} in stopped after broadcast`);
  });

  it('broadcast enter pre-operational (0x80, node-ID 0): both 0x7F, no Tilt', async () => {
    const since = nmt('enterPreOperational', 0);
    await master.restore();
    for (const node of [A, B]) {
      const hb = await lib.heartbeat(bus, node, 0x7f, since, 'after broadcast NMT enter pre-operational');
      await noTilt(node, hb, `node ${node} in pre-operational after broadcast`);
    }
  });

  for (const [method, code, name] of [['resetCommunication', 0x82, 'reset communication'],
    ['resetNode', 0x81, 'reset node']]) {
    it(`broadcast ${name} (${lib.hex(code)}, node-ID 0): both boot-up 0x00, then the start-up state`, async () => {
      const go = nmt('startNode', 0);
      await master.restore();
      for (const node of [A, B]) await lib.heartbeat(bus, node, 0x05, go, `broadcast NMT start before ${name}`);
      const since = nmt(method, 0);
      await master.restore();
      for (const node of [A, B]) {
        await bootsToStartupState(node, since, `after broadcast NMT ${name}`);
        await fastHeartbeat(node);
      }
    });
  }
});
