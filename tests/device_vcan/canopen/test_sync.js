'use strict';
// 4. node-canopen produces SYNC (0x080, 0x1005/0x1006 of the master); over SDO the master sets
// Tilt's transmission type (0x1800:2) to 1 (every SYNC), then 3 (every third SYNC), and counts.
//
// The counts are robust to a slow VM: at every point of the bus log the Tilts so far must not
// exceed what the SYNCs so far allow (a Tilt without its SYNC is a cyclic transmission), after
// the last SYNC the expected total must arrive (generous timeout), and then nothing more until
// two further heartbeats of the device.
//
// Sources: CiA 301 v4.2.0 7.2.5 (SYNC, COB-ID 0x080 by default, empty frame without counter),
// 7.2.2.2 and 7.5.2.35 (TPDO transmission type: 1..240 = synchronous, sent after every n-th SYNC;
// 254/255 event-driven), 7.5.2.5/6 (0x1005 COB-ID SYNC, 0x1006 communication cycle period in us);
// node-canopen 6.2.1 source/protocol/sync.js (generator: setInterval of 0x1006 / 1000 ms).

const { describe, it, before, after } = require('node:test');
const assert = require('node:assert/strict');
const lib = require('./lib');

const { DataType } = lib.canopen;
const NODE = 5;
const TILT = 0x180 + NODE;
const SYNC = 0x080;
const PERIOD_US = 100000;

describe('synchronous Tilt on node-canopen SYNC', () => {
  let bus;
  let master;
  let dev;

  const isSync = (f) => f.dir === 'tx' && f.id === SYNC;
  const isTilt = (f) => f.dir === 'rx' && f.id === TILT;

  before(async () => {
    bus = await lib.Bus.open();
    master = new lib.Master(bus);
    master.addServer(NODE);
    master.device.eds.setSyncCobId(SYNC);
    master.device.eds.setSyncCyclePeriod(PERIOD_US);
    master.device.eds.setSyncGenerationEnable(false);
    master.start();
    dev = new lib.Inclino({ node: NODE, seed: 3 });
    await dev.start(bus);
    await lib.sdo('download 0x1017 = 100 ms', master.download(NODE, 0x1017, 0, 100, DataType.UNSIGNED16));
  });

  after(async () => {
    if (master) master.stop();
    if (dev) await dev.stop();
    if (bus) await bus.close();
  });

  /**
   * Sets 0x1800:2 = `type`, starts the node, checks that no Tilt comes without SYNC, runs the
   * master's SYNC generator for `syncs` SYNCs and checks one Tilt per `type` SYNCs.
   */
  async function run(type, syncs) {
    await lib.sdo(`download 0x1800:2 (Tilt transmission type) = ${type}`,
      master.download(NODE, 0x1800, 2, type, DataType.UNSIGNED8));
    const got = await lib.sdo('upload 0x1800:2', master.upload(NODE, 0x1800, 2, DataType.UNSIGNED8));
    assert.equal(got, type, `0x1800:2 reads ${got} after writing ${type}`);

    const go = bus.mark();
    master.device.nmt.startNode(NODE);
    const op = await lib.heartbeat(bus, NODE, 0x05, go, `after NMT start to node ${NODE}`);
    const quietEnd = await lib.laterHeartbeats(bus, NODE, op.seq, 2, 'before the first SYNC');
    const unasked = bus.received((f) => f.id === TILT, op.seq, quietEnd.seq);
    assert.equal(unasked.length, 0, `transmission type ${type}, no SYNC yet: expected no Tilt over 2 ` +
      `heartbeats in operational, came ${unasked.length} (still event-driven?)`);

    const start = bus.mark();
    let sent = 0;
    const lastSync = new Promise((resolve) => {
      const onMessage = (m) => {
        if (m.id !== SYNC) return;
        sent += 1;
        if (sent === syncs) {
          master.device.eds.setSyncGenerationEnable(false);
          master.device.off('message', onMessage);
          resolve();
        }
      };
      master.device.on('message', onMessage);
    });
    master.device.eds.setSyncGenerationEnable(true);
    await lib.within(lastSync, syncs * PERIOD_US / 1000 * 5 + 10000,
      () => `node-canopen sent ${sent} of ${syncs} SYNC frames`);
    const expected = Math.floor(syncs / type);
    let seen = 0;
    await bus.waitFor((f) => f.id === TILT && ++seen === expected, {
      since: start, timeoutMs: 10000,
      what: `${expected} Tilt frames for ${syncs} SYNCs at transmission type ${type}`,
      explain: () => `came ${seen}; device ${dev.status()}`,
    });
    const settle = await lib.laterHeartbeats(bus, NODE, bus.mark() - 1, 2, 'after the last SYNC');

    // Replay the log: Tilts may never run ahead of the SYNCs that allow them.
    let s = 0;
    let t = 0;
    let intervals = [0];
    for (const f of bus.log.slice(start, settle.seq)) {
      if (isSync(f)) {
        s += 1;
        intervals.push(0);
      } else if (isTilt(f)) {
        t += 1;
        intervals[intervals.length - 1] += 1;
        assert.ok(t <= Math.floor(s / type), `transmission type ${type}: Tilt #${t} came after ` +
          `${s} SYNCs (at most ${Math.floor(s / type)} allowed); Tilts per SYNC interval: ${intervals.join(',')}`);
      }
    }
    intervals = intervals.slice(1);
    assert.equal(t, expected, `transmission type ${type}: expected ${expected} Tilts for ${syncs} SYNCs ` +
      `(up to 2 heartbeats after the last), came ${t}; per SYNC interval: ${intervals.join(',')}`);

    const stop = bus.mark();
    master.device.nmt.enterPreOperational(NODE);
    await lib.heartbeat(bus, NODE, 0x7f, stop, `after NMT enter pre-operational to node ${NODE}`);
  }

  it('transmission type 1: one Tilt per SYNC', async () => {
    await run(1, 20);
  });

  it('transmission type 3: one Tilt per third SYNC', async () => {
    await run(3, 21);
  });
});
