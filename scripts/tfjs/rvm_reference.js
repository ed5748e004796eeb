// Reference outputs of the RVM matting graph (rvm.json) from TF.js itself (CPU backend, float32),
// for tests/pose/graph_model_test.cpp (GraphModelRvm). Two frames in a row (messi5.jpg, the second
// shifted by 12 px as if the camera panned), so the recurrent state is exercised: the first call
// starts from zero states, the second takes the first's r1o..r4o. Run with downsample_ratio 1
// (the refiner branch not taken) and 0.5 (taken).
//
//   (cd scripts/tfjs && npm ci) && node scripts/tfjs/rvm_reference.js
// Writes tests/pose/data/rvm/: input_<i>.npy (uint8 [1,H,W,3]) and <ratio>_<i>_<output>.npy.
'use strict';
const path = require('path');
const { tf, ROOT, loadModel, writeNpy } = require('./common');
const { execFileSync } = require('child_process');

const OUT = path.join(ROOT, 'tests', 'pose', 'data', 'rvm');
const W = 224, H = 144;  // small and not square

function frameBytes(index) {
  const file = '/usr/share/doc/opencv-doc/examples/data/messi5.jpg';
  const out = execFileSync('ffmpeg', ['-v', 'error', '-i', file, '-vf', `crop=iw-12:ih:${12 * index}:0,scale=${W}:${H}:flags=bilinear`,
    '-frames:v', '1', '-f', 'rawvideo', '-pix_fmt', 'rgb24', '-'], { maxBuffer: 1 << 26 });
  if (out.length !== W * H * 3) throw new Error(`ffmpeg gave ${out.length} bytes`);
  return new Uint8Array(out);
}

async function main() {
  await tf.setBackend('cpu');
  const { model, outputKeys, outputNodes } = await loadModel('rvm');
  const frames = [frameBytes(0), frameBytes(1)];
  frames.forEach((f, i) => writeNpy(path.join(OUT, `input_${i}.npy`), f, [1, H, W, 3]));
  for (const ratio of [1, 0.5]) {
    let state = [0, 1, 2, 3].map(() => tf.zeros([1, 1, 1, 1]));
    for (let i = 0; i < frames.length; ++i) {
      const f = new Float32Array(frames[i].length);
      for (let k = 0; k < f.length; ++k) f[k] = Math.fround(frames[i][k] / 255);
      const feeds = { src: tf.tensor4d(f, [1, H, W, 3]), downsample_ratio: tf.scalar(ratio),
        r1i: state[0], r2i: state[1], r3i: state[2], r4i: state[3] };
      const outs = await model.executeAsync(feeds, outputNodes);
      const byKey = {};
      outputKeys.forEach((k, j) => { byKey[k] = outs[j]; });
      for (const k of outputKeys) {
        if (k !== 'pha' && !(k === 'fgr' && i === 1)) continue;  // keep the folder small
        const t = byKey[k];
        writeNpy(path.join(OUT, `${ratio}_${i}_${k}.npy`), Float32Array.from(t.dataSync()), t.shape);
        console.log(ratio, i, k, JSON.stringify(t.shape));
      }
      state = ['r1o', 'r2o', 'r3o', 'r4o'].map((k) => byKey[k]);
    }
  }
}

main().catch((e) => { console.error(e); process.exit(1); });
