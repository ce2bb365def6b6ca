'use strict';
// 5. A corrupt parameter store makes inclino-device start on factory defaults with EMCY 0x6300
// (README: store fault). node-canopen's EMCY consumer decodes the frame; node-canopen's SDO client
// reads the error register 0x1001 and the pre-defined error field 0x1003 (EMCY history) and
// clears it.
//
// Sources: CiA 301 v4.2.0 7.2.7 (EMCY: 8 bytes, error code UNSIGNED16, error register 0x1001,
// 5 bytes manufacturer-specific; COB-ID 0x080+n), 7.5.2.2 (0x1001: bit 0 generic error is set
// whenever any error is present), 7.5.2.3 (0x1003: sub 0 number of errors, sub 1 the newest,
// bits 0..15 error code, 16..31 additional information; writing 0 to sub 0 deletes the history,
// any other value aborts 0x06090030), Table 21 (error code 0x6300 software, data set);
// CANopenNode CO_Emergency.c (OD_read_1003: a sub-index above the count aborts 0x08000024,
// OD_write_1003: non-zero aborts 0x06090030, as CiA 301); node-canopen 6.2.1 source/protocol/emcy.js
// ('emergency' event, frames of 8 bytes only).

const { describe, it, before, after } = require('node:test');
const assert = require('node:assert/strict');
const lib = require('./lib');

const { Eds, DataType } = lib.canopen;
const NODE = 5;
const EMCY = 0x080 + NODE;

describe('EMCY 0x6300 on a corrupt store: node-canopen consumer and 0x1003 history', () => {
  let bus;
  let master;
  let dev;
  let emergency;

  before(async () => {
    const eds = Eds.fromFile(lib.writeEds(NODE));
    bus = await lib.Bus.open();
    master = new lib.Master(bus);
    master.device.mapRemoteNode({ id: NODE, eds, skipPdo: true, skipSdo: true, skipNmt: true });
    if (!master.device.eds.getEntry(0x1028)) {
      // The EDS gives no usable 0x1014 to node-canopen: the predefined connection set's EMCY.
      master.device.eds.addEmcyConsumer(EMCY);
    }
    master.addServer(NODE);
    master.start();
    emergency = new Promise((resolve) => master.device.emcy.on('emergency', (e) => {
      if (e.cobId === EMCY) resolve(e.em);
    }));
    dev = new lib.Inclino({ node: NODE, seed: 3, storeText: 'inclino-store v1 gen=7 crc32=00000000 len=9\n{corrupt\n' });
    await dev.start(bus);
  });

  after(async () => {
    if (master) master.stop();
    if (dev) await dev.stop();
    if (bus) await bus.close();
  });

  it('the EMCY consumer decodes 0x6300 with error register bit 0', async () => {
    const em = await lib.within(emergency, 15000, () => {
      const raw = bus.received((f) => f.id === EMCY).map(lib.frameText);
      return `expected node-canopen's EMCY consumer to report an emergency on ${lib.hex(EMCY, 3)} ` +
        `within 15 s of the start on a corrupt store; raw ${lib.hex(EMCY, 3)} frames: ` +
        `${raw.length ? raw.join(' ') : 'none'} (node-canopen ignores frames that are not 8 bytes)`;
    });
    assert.equal(em.code, 0x6300, `EMCY error code: expected 0x6300 (store fault), decoded ${lib.hex(em.code, 4)}`);
    assert.equal(em.register & 0x01, 0x01, `EMCY error register ${lib.hex(em.register)}: bit 0 (generic) must be set`);
    const reg = await lib.sdo('upload 0x1001', master.upload(NODE, 0x1001, 0, DataType.UNSIGNED8));
    assert.equal(reg, em.register, `0x1001 reads ${lib.hex(reg)}, the EMCY carried ${lib.hex(em.register)}`);
  });

  it('0x1003 holds 0x6300 as the newest error; writing 0 clears it, then sub 1 aborts, writing 1 aborts 0x06090030', async () => {
    await lib.within(emergency, 15000, () => `no EMCY from node ${NODE}`);
    const n = await lib.sdo('upload 0x1003:0 (number of errors)', master.upload(NODE, 0x1003, 0, DataType.UNSIGNED8));
    assert.ok(n >= 1, `0x1003:0: expected at least 1 error after EMCY 0x6300, read ${n}`);
    const newest = await lib.sdo('upload 0x1003:1 (newest error)', master.upload(NODE, 0x1003, 1, DataType.UNSIGNED32));
    assert.equal(newest & 0xffff, 0x6300, `0x1003:1: expected error code 0x6300 in bits 0..15, read ${lib.hex(newest >>> 0, 8)}`);
    await lib.sdo('download 0x1003:0 = 0 (clear the history)', master.download(NODE, 0x1003, 0, 0, DataType.UNSIGNED8));
    const after0 = await lib.sdo('upload 0x1003:0 after clearing', master.upload(NODE, 0x1003, 0, DataType.UNSIGNED8));
    assert.equal(after0, 0, `0x1003:0 after writing 0: expected 0, read ${after0}`);
    // The cleared entry is gone: CANopenNode aborts 0x08000024 (no data), 0x06090011 is as clear.
    await assert.rejects(master.upload(NODE, 0x1003, 1, DataType.UNSIGNED32), (e) => {
      assert.ok([0x08000024, 0x06090011].includes(e.code), `upload 0x1003:1 of an empty history: ` +
        `expected abort 0x08000024 or 0x06090011, got ${lib.sdoErrorText(e)}`);
      return true;
    });
    await assert.rejects(master.download(NODE, 0x1003, 0, 1, DataType.UNSIGNED8), (e) => {
      assert.equal(e.code, 0x06090030, `download 0x1003:0 = 1: expected abort 0x06090030, got ${lib.sdoErrorText(e)}`);
      return true;
    });
  });
});
