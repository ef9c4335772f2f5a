// The pure parts of the viewer's drawing of localized events (web/src/localize.js): the pose
// read from the event's quaternion, how the localization ended, the matched objects to outline
// and the line shown. No browser: run by CTest (web.localize) or `node --test web/test/`.
import assert from 'node:assert/strict';
import { describe, it } from 'node:test';

import { localizedPose, localizedState, localizedSummary, matchedObjects, yawOf } from
    '../src/localize.js';

// A quaternion [x, y, z, w] turning `yaw` about z.
const aboutZ = (yaw) => [0, 0, Math.sin(yaw / 2), Math.cos(yaw / 2)];

function event(fields) {
  return {
    source: 'frame', stamp: 1.5, frame: 'base_footprint', planar: true, accepted: true,
    ambiguous: false, fused: false,
    best: {
      pose: { translation: [1.25, -0.5, 0.0], rotation: aboutZ(0.75) },
      covariance: new Array(36).fill(0), score: 0.8125, fitness_m: 0.01, converged: true,
      matches: [{ instance: 2, class: 'chair', object: 7, residual_m: 0.01 },
                { instance: 3, class: 'tv', object: 4, residual_m: 0.02 }],
    },
    ...fields,
  };
}

const objects = [
  { id: 4, class: 'tv', box: { min: [0, 2, 0.5], max: [0.8, 2.4, 1.0] } },
  { id: 5, class: 'cup', box: { min: [1, 1, 0.7], max: [1.1, 1.1, 0.8] } },
  { id: 7, class: 'chair', box: { min: [-1, 0, 0], max: [-0.5, 0.5, 0.9] } },
];

describe('localized events as the viewer draws them', () => {
  it('reads the yaw of a quaternion about z, on both sides of pi', () => {
    for (const yaw of [0, 0.75, -2.5, 3.1, -3.1]) {
      assert.ok(Math.abs(yawOf(aboutZ(yaw)) - yaw) < 1e-12, `yaw ${yaw}`);
    }
    // A camera-like rotation with roll and pitch keeps its heading: x turned by 90 deg about z,
    // then tilted about the new y axis.
    const c = Math.cos(Math.PI / 8);
    const s = Math.sin(Math.PI / 8);
    const z90 = [0, 0, Math.SQRT1_2, Math.SQRT1_2];
    const tilt = [0, s, 0, c];  // about y
    const [ax, ay, az, aw] = z90;
    const [bx, by, bz, bw] = tilt;
    const q = [aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
               aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz];
    assert.ok(Math.abs(yawOf(q) - Math.PI / 2) < 1e-12);
  });

  it('draws the best pose at its translation and yaw, and none without a pose', () => {
    const pose = localizedPose(event({}));
    assert.deepEqual(pose.position, [1.25, -0.5, 0.0]);
    assert.ok(Math.abs(pose.yaw - 0.75) < 1e-12);
    assert.equal(localizedPose(event({ best: undefined, refused: 'too few objects' })), null);
  });

  it('says how the localization ended', () => {
    assert.equal(localizedState(event({ fused: true, sequence: 7 })), 'fused');
    assert.equal(localizedState(event({ source: 'localize' })), 'accepted');
    assert.equal(localizedState(event({ ambiguous: true })), 'ambiguous');
    assert.equal(localizedState(event({ accepted: false })), 'not accepted');
    assert.equal(localizedState(event({ best: undefined })), 'refused');
  });

  it('outlines each matched object once, from the object list, in the order of the matches', () => {
    const e = event({});
    e.best.matches.push({ instance: 4, class: 'chair', object: 7, residual_m: 0.03 });
    e.best.matches.push({ instance: 5, class: 'sofa', object: 99, residual_m: 0.03 });
    assert.deepEqual(matchedObjects(e, objects),
                     [{ id: 7, box: objects[2].box }, { id: 4, box: objects[0].box }]);
    assert.deepEqual(matchedObjects(event({ best: undefined }), objects), []);
  });

  it('writes one line with the pose, score and matched objects, or why it was refused', () => {
    assert.equal(localizedSummary(event({ fused: true, sequence: 7 })),
                 'frame 7 fused at (1.25, -0.50), yaw 0.75 rad, score 0.81, 2 objects');
    assert.equal(localizedSummary(event({ source: 'localize', ambiguous: true })),
                 'localize: ambiguous at (1.25, -0.50), yaw 0.75 rad, score 0.81, 2 objects');
    assert.equal(localizedSummary(event({ accepted: false, refused: 'not accepted: low score' })),
                 'a frame: not accepted at (1.25, -0.50), yaw 0.75 rad, score 0.81, 2 objects; ' +
                 'not accepted: low score');
    assert.equal(localizedSummary(event({ best: undefined, refused: 'too few objects: 0' })),
                 'a frame refused: too few objects: 0');
  });
});
