'use strict';
// 6. Two unconfigured devices (--node unconfigured, --serial 1001 and 1002) on one bus: node-canopen's
// LSS master finds them one at a time by fastscan, gives them node-IDs 10 and 11, switches them
// back to waiting, and both boot up and send heartbeats as 10 and 11 with the serial numbers the
// fastscan found. A third fastscan finds nobody.
//
// The identical answers of both slaves are merged by can_relay.py as the bus would (see there).
//
// Sources: CiA 305 v3.0.0 (LSS: fastscan 0x51 with bit check 0x80 = reset, answers 0x4F; only
// non-configured slaves in waiting take part; configure node-ID 0x11 answer [0x11, error 0];
// switch state global 0x04 [0 = waiting]: a slave with a newly configured node-ID then performs
// the NMT reset communication and boots with it), CiA 301 v4.2.0 7.2.8.3.2.2 (boot-up 0x00) and
// 7.5.2.29 (0x1018); node-canopen 6.2.1 source/protocol/lss.js (fastscan, configureNodeId,
// switchModeGlobal).

const { describe, it, before, after } = require('node:test');
const assert = require('node:assert/strict');
const lib = require('./lib');

const { Eds, DataType, LssMode } = lib.canopen;
const SERIALS = [1001, 1002];
const IDS = [10, 11];

describe('LSS fastscan of two unconfigured devices by node-canopen', () => {
  let bus;
  let master;
  let eds;
  const devs = [];
  const found = []; // fastscan results, in the order found

  before(async () => {
    eds = Eds.fromFile(lib.writeEds(1));
    bus = await lib.Bus.open();
    master = new lib.Master(bus);
    for (const id of IDS) master.addServer(id);
    master.start();
    for (const [i, serial] of SERIALS.entries()) {
      const d = new lib.Inclino({ node: 'unconfigured', seed: 20 + i, serial });
      devs.push(d);
    }
    await Promise.all(devs.map((d) => d.start(bus, { bootUp: false })));
    bus.setLssSlaves(SERIALS.length);
  });

  after(async () => {
    if (master) master.stop();
    for (const d of devs) await d.stop();
    if (bus) await bus.close();
  });

  const lssTail = (since) => bus.log.slice(since).filter((f) => f.id === 0x7e4 || f.id === 0x7e5)
    .slice(-12).map(lib.frameText).join(' ');

  /** node-canopen's fastscan; an LssError names the step and the last LSS frames. */
  async function fastscan(why) {
    const since = bus.mark();
    try {
      return await master.device.lss.fastscan({ timeout: lib.LSS_TIMEOUT_MS });
    } catch (e) {
      assert.fail(`${why}: node-canopen's fastscan failed: ${e.message} (no answer to the check ` +
        `of the number found); last LSS frames (> sent, < received): ${lssTail(since)}`);
    }
  }

  /** Fastscans until a slave is found (a slave may still be starting), at most 60 s. */
  async function fastscanOne(why) {
    const deadline = Date.now() + 60000;
    for (;;) {
      const r = await fastscan(why);
      if (r) return r;
      if (Date.now() > deadline) {
        assert.fail(`${why}: no unconfigured slave answered node-canopen's fastscan (0x7E5 0x51, ` +
          `bit check 0x80) within 60 s; LSS answers seen: ` +
          `${bus.received((f) => f.id === 0x7e4).slice(-8).map(lib.frameText).join(' ') || 'none'}; ` +
          `devices: ${devs.map((d) => d.status()).join(' | ')}`);
      }
    }
  }

  for (const [k, id] of IDS.entries()) {
    it(`fastscan #${k + 1} finds one slave, node-ID ${id}, boot-up and heartbeat as ${id}`, async () => {
      const r = await fastscanOne(`fastscan #${k + 1}`);
      const serials = found.map((f) => f.serialNumber);
      assert.ok(SERIALS.includes(r.serialNumber) && !serials.includes(r.serialNumber),
        `fastscan #${k + 1} found serial ${r.serialNumber}; expected one of ${SERIALS} not found ` +
        `before (${serials.join(', ') || 'none'})`);
      for (const [sub, key] of [[1, 'vendorId'], [2, 'productCode'], [3, 'revisionNumber']]) {
        const want = eds.getSubEntry(0x1018, sub)?.value;
        assert.equal(r[key], want, `fastscan ${key}: found ${lib.hex(r[key] >>> 0, 8)}, the EDS 0x1018:${sub} says ${want}`);
      }
      found.push(r);
      bus.setLssSlaves(SERIALS.length - found.length); // the configured one no longer answers
      try {
        await master.device.lss.configureNodeId(id, lib.LSS_TIMEOUT_MS);
      } catch (e) {
        assert.fail(`LSS configure node-ID ${id} (0x7E5 [11 ${id.toString(16)}]) to serial ` +
          `${r.serialNumber}: ${e.message}${e.code !== undefined ? ` (error code ${e.code})` : ''}`);
      }
      const since = bus.mark();
      master.device.lss.switchModeGlobal(LssMode.OPERATION); // 0 = waiting
      const up = await bus.waitFor((f) => f.id === 0x700 + id && f.data.length === 1 && f.data[0] === 0, {
        since, timeoutMs: 15000,
        what: `the boot-up ${lib.hex(0x700 + id, 3)} [00] after LSS configure node-ID ${id} and switch to waiting`,
        explain: (fr) => `came: ${lib.summarize(fr)}; devices: ${devs.map((d) => d.status()).join(' | ')}`,
      });
      const hb = await lib.laterHeartbeats(bus, id, up.seq, 1, `heartbeat of node ${id}`);
      assert.ok([0x7f, 0x05].includes(hb.data[0]), `node ${id} heartbeat ${lib.stateText(hb.data[0])}`);
      const serial = await lib.sdo(`upload 0x1018:4 from node ${id}`, master.upload(id, 0x1018, 4, DataType.UNSIGNED32));
      assert.equal(serial, r.serialNumber, `node ${id} reports serial ${serial}, the fastscan configured ${r.serialNumber}`);
    });
  }

  it('a third fastscan finds nobody; both nodes still send heartbeats as 10 and 11', async () => {
    const r = await fastscan('fastscan #3');
    assert.equal(r, null, `a configured slave answered fastscan: ${JSON.stringify(r)}`);
    const since = bus.mark();
    for (const id of IDS) await lib.laterHeartbeats(bus, id, since - 1, 1, `heartbeat of node ${id} at the end`);
  });
});
