'use strict';
// 2. node-canopen's SDO client reads 0x1000, 0x1008 (device name, VISIBLE_STRING longer than 4
// bytes: a segmented upload) and 0x1018, and gets the CiA 301 abort for an absent object.
//
// Sources: CiA 301 v4.2.0 7.2.4.3 (SDO protocols: initiate upload response 0x41 = segmented with
// size indicated, 0x43..0x4F expedited; upload segment request 0x60/0x70, response toggle bit 4,
// bit 0 = last), 7.5.2.1 (0x1000), 7.5.2.8 (0x1008), 7.5.2.29 (0x1018), Table 22 (abort
// 0x06020000 object does not exist); node-canopen 6.2.1 source/protocol/sdo_client.js.

const { describe, it, before, after } = require('node:test');
const assert = require('node:assert/strict');
const lib = require('./lib');

const { Eds, DataType } = lib.canopen;
const NODE = 5;

describe('node-canopen SDO client against inclino-device', () => {
  let bus;
  let master;
  let dev;
  let eds;

  before(async () => {
    eds = Eds.fromFile(lib.writeEds(NODE));
    bus = await lib.Bus.open();
    master = new lib.Master(bus);
    master.addServer(NODE);
    master.start();
    dev = new lib.Inclino({ node: NODE, seed: 3 });
    await dev.start(bus);
  });

  after(async () => {
    if (master) master.stop();
    if (dev) await dev.stop();
    if (bus) await bus.close();
  });

  it('0x1000 device type = 0x0000019A (expedited upload)', async () => {
    const v = await lib.sdo('upload 0x1000:0', master.upload(NODE, 0x1000, 0, DataType.UNSIGNED32));
    assert.equal(v, 0x0000019a, `0x1000: expected 0x0000019A, read ${lib.hex(v, 8)}`);
  });

  it('0x1008 device name: VISIBLE_STRING > 4 bytes by segmented upload, as in the EDS', async () => {
    const since = bus.mark();
    const name = await lib.sdo('upload 0x1008:0 (device name)',
      master.upload(NODE, 0x1008, 0, DataType.VISIBLE_STRING));
    assert.equal(typeof name, 'string');
    assert.ok(name.length > 4, `0x1008: expected a name longer than 4 bytes, read '${name}'`);
    const rsp = bus.received((f) => f.id === 0x580 + NODE, since);
    assert.ok(rsp.length >= 2, `expected an initiate response and segments, came ${rsp.map(lib.frameText).join(' ')}`);
    assert.equal(rsp[0].data[0], 0x41, `initiate upload response of 0x1008: expected 0x41 (segmented, ` +
      `size indicated), came ${lib.hex(rsp[0].data[0])}`);
    assert.equal(rsp[0].data.readUInt32LE(4), Buffer.byteLength(name, 'latin1'),
      'the size in the initiate response differs from the bytes uploaded');
    const entry = eds.getEntry(0x1008);
    assert.ok(entry, 'the EDS has no 0x1008');
    assert.equal(entry.dataType, DataType.VISIBLE_STRING, `EDS 0x1008 DataType: expected 0x0009, is ${entry.dataType}`);
    assert.equal(name, entry.value, `0x1008 read '${name}', the EDS says '${entry.value}'`);
  });

  it('0x1018 identity: 4 entries, vendor, product and revision as in the EDS', async () => {
    const n = await lib.sdo('upload 0x1018:0', master.upload(NODE, 0x1018, 0, DataType.UNSIGNED8));
    assert.equal(n, 4, `0x1018:0: expected 4, read ${n}`);
    for (const [sub, name] of [[1, 'vendor-ID'], [2, 'product code'], [3, 'revision number']]) {
      const v = await lib.sdo(`upload 0x1018:${sub}`, master.upload(NODE, 0x1018, sub, DataType.UNSIGNED32));
      const want = eds.getSubEntry(0x1018, sub)?.value;
      assert.equal(v, want, `0x1018:${sub} ${name}: read ${lib.hex(v, 8)}, the EDS says ${want === undefined ? 'nothing' : lib.hex(want, 8)}`);
    }
    await lib.sdo('upload 0x1018:4', master.upload(NODE, 0x1018, 4, DataType.UNSIGNED32));
  });

  it('an absent object aborts with 0x06020000', async () => {
    await assert.rejects(master.upload(NODE, 0x1234, 0, DataType.UNSIGNED32), (e) => {
      assert.equal(e.code, 0x06020000, `upload 0x1234:0: expected abort 0x06020000, got ${lib.sdoErrorText(e)}`);
      return true;
    });
  });
});
