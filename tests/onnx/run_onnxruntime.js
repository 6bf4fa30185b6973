#!/usr/bin/env node
// Runs a `ddq export` model in onnxruntime (CPU) over a batch of observations, as a robot-side
// runtime would: from the .onnx file alone.
//
// usage: node run_onnxruntime.js MODEL.onnx OBS.bin Q_OUT.bin
//   OBS.bin    N x 30 float32, little-endian, one observation after another
//   Q_OUT.bin  written: N x |A| float32, little-endian, the runtime's Q-values
// Prints one JSON line: the session's input/output names and shapes, the greedy action of each
// observation (argmax of its row, first on ties), that action's acceleration from the model's
// "ddq.actions" metadata, and the metadata keys found. Exits 1 on any error.
// onnxruntime-node comes from scripts/setup (npm ci in tests/onnx).
'use strict';

const fs = require('fs');

// The model's metadata_props (ModelProto field 14: StringStringEntryProto {key = 1, value = 2}),
// read from the protobuf wire format directly: onnxruntime's JavaScript API does not expose them.
function readMetadataProps(buf) {
  const varint = (pos) => {
    let v = 0;
    let scale = 1;
    for (;;) {
      if (pos >= buf.length) throw new Error('truncated varint');
      const b = buf[pos++];
      v += (b & 0x7f) * scale;
      if ((b & 0x80) === 0) return [v, pos];
      scale *= 128;
    }
  };
  // Calls visit(field, bytes) for each length-delimited field of buf[begin, end).
  const fields = (begin, end, visit) => {
    let pos = begin;
    while (pos < end) {
      let key;
      [key, pos] = varint(pos);
      const field = Math.floor(key / 8);
      const wire = key % 8;
      if (wire === 0) {
        [, pos] = varint(pos);
      } else if (wire === 1) {
        pos += 8;
      } else if (wire === 5) {
        pos += 4;
      } else if (wire === 2) {
        let len;
        [len, pos] = varint(pos);
        if (pos + len > end) throw new Error('truncated field ' + field);
        visit(field, pos, pos + len);
        pos += len;
      } else {
        throw new Error('unsupported wire type ' + wire);
      }
    }
  };
  const props = {};
  fields(0, buf.length, (field, b, e) => {
    if (field !== 14) return;
    let key = '';
    let value = '';
    fields(b, e, (f, sb, se) => {
      const s = buf.toString('utf8', sb, se);
      if (f === 1) key = s;
      if (f === 2) value = s;
    });
    props[key] = value;
  });
  return props;
}

async function main() {
  const [modelPath, obsPath, outPath] = process.argv.slice(2);
  if (!modelPath || !obsPath || !outPath) {
    throw new Error('usage: node run_onnxruntime.js MODEL.onnx OBS.bin Q_OUT.bin');
  }
  let ort;
  try {
    ort = require('onnxruntime-node');
  } catch (e) {
    throw new Error('onnxruntime-node is not installed (run scripts/setup): ' + e.message);
  }
  const meta = readMetadataProps(fs.readFileSync(modelPath));
  const actions = JSON.parse(meta['ddq.actions']);
  const dim = JSON.parse(meta['ddq.observation']).dim;

  const raw = fs.readFileSync(obsPath);
  if (raw.length % (4 * dim) !== 0) throw new Error(obsPath + ': not a multiple of ' + dim + ' floats');
  const n = raw.length / (4 * dim);
  const obs = new Float32Array(n * dim);
  const view = new DataView(raw.buffer, raw.byteOffset, raw.length);
  for (let k = 0; k < obs.length; ++k) obs[k] = view.getFloat32(4 * k, true);

  const session = await ort.InferenceSession.create(modelPath, { executionProviders: ['cpu'] });
  const result = await session.run({ obs: new ort.Tensor('float32', obs, [n, dim]) });
  const q = result.q;
  const numActions = q.dims[1];

  const out = Buffer.alloc(4 * q.data.length);
  for (let k = 0; k < q.data.length; ++k) out.writeFloatLE(q.data[k], 4 * k);
  fs.writeFileSync(outPath, out);

  const greedy = [];
  const accelerations = [];
  for (let j = 0; j < n; ++j) {
    let best = 0;
    for (let a = 1; a < numActions; ++a) {
      if (q.data[j * numActions + a] > q.data[j * numActions + best]) best = a;
    }
    greedy.push(best);
    accelerations.push(actions[best]);
  }
  const shapes = (m) => (m || []).map((v) => ({ name: v.name, shape: v.shape, type: v.type }));
  console.log(JSON.stringify({
    onnxruntime: ort.env.versions,
    input_names: session.inputNames,
    output_names: session.outputNames,
    inputs: shapes(session.inputMetadata),
    outputs: shapes(session.outputMetadata),
    q_dims: q.dims,
    metadata_keys: Object.keys(meta),
    actions: greedy,
    accelerations,
  }));
}

main().catch((e) => {
  console.error('run_onnxruntime.js: ' + (e && e.message ? e.message : e));
  process.exit(1);
});
