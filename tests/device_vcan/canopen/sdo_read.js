'use strict';
// Reads object dictionary entries of one node with node-canopen's SDO client and prints them as
// one JSON object, for the python tests that want an independent CANopen master's view:
//
//   node sdo_read.js NODE INDEX:SUB:TYPE...     e.g. node sdo_read.js 1 0x2101:14:VISIBLE_STRING
//
// TYPE is a node-canopen DataType name (UNSIGNED32, INTEGER16, VISIBLE_STRING, ...). Prints
// {"0x2101:14": "EOL-3", ...}; exits 1 naming the entry on an abort or a timeout.
//
// Sources: node-canopen 6.2.1 source/protocol/sdo_client.js (upload, DataType); CiA 301 v4.2.0
// 7.2.4.3 (SDO upload, expedited and segmented).

const lib = require('./lib');

async function main(argv) {
  if (argv.length < 2) {
    console.error('usage: node sdo_read.js NODE INDEX:SUB:TYPE...');
    return 2;
  }
  const node = Number(argv[0]);
  const bus = await lib.Bus.open();
  const master = new lib.Master(bus);
  master.addServer(node);
  master.start();
  const out = {};
  try {
    for (const spec of argv.slice(1)) {
      const [index, sub, type] = spec.split(':');
      const dataType = lib.canopen.DataType[type];
      if (dataType === undefined) throw new Error(`${spec}: no DataType ${type}`);
      const v = await lib.sdo(`upload ${index}:${sub}`,
        master.upload(node, Number(index), Number(sub), dataType));
      out[`${index}:${sub}`] = typeof v === 'bigint' ? Number(v) : v;
    }
  } finally {
    master.stop();
    await bus.close();
  }
  console.log(JSON.stringify(out));
  return 0;
}

main(process.argv.slice(2)).then((code) => { process.exitCode = code; }, (e) => {
  console.error(e.message);
  process.exitCode = 1;
});
