// The localized event (GET .../events): where a localization put the robot, as the viewer
// draws it: the best pose as a disc and an arrow on the floor, and the map objects its
// detections matched outlined. Pure functions of the event, so that node tests them alone.

/** Yaw (rad, about z from the map's x axis) of a unit quaternion [x, y, z, w]. */
export function yawOf([x, y, z, w]) {
  return Math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
}

/**
 * The best pose of a localized event as {position: [x, y, z] (m), yaw (rad)}, or null when the
 * localization found none (it was refused before any pose).
 */
export function localizedPose(event) {
  const pose = event.best?.pose;
  if (!pose) return null;
  return { position: pose.translation, yaw: yawOf(pose.rotation) };
}

/**
 * How the localization ended: 'fused' (a frame was fused at the pose), 'accepted' (accepted and
 * unambiguous, nothing fused: POST .../localize), 'ambiguous', 'not accepted' or 'refused'.
 */
export function localizedState(event) {
  if (event.fused) return 'fused';
  if (!event.best) return 'refused';
  if (event.ambiguous) return 'ambiguous';
  return event.accepted ? 'accepted' : 'not accepted';
}

/**
 * The matched objects to outline, [{id, box}], from the session's object list [{id, box}]: each
 * matched object once, in the order of the matches; objects no longer in the list are left out.
 */
export function matchedObjects(event, objects) {
  const byId = new Map(objects.map((o) => [o.id, o]));
  const out = [];
  const seen = new Set();
  for (const m of event.best?.matches ?? []) {
    const o = byId.get(m.object);
    if (!o || seen.has(m.object)) continue;
    seen.add(m.object);
    out.push({ id: o.id, box: o.box });
  }
  return out;
}

/** One line about the event, e.g. "frame 7 fused at (1.20, -0.40), yaw 0.52 rad, score 0.81, 3 objects". */
export function localizedSummary(event) {
  const state = localizedState(event);
  const what = event.source === 'frame'
    ? (event.sequence !== undefined ? `frame ${event.sequence}` : 'a frame') : 'localize';
  const pose = localizedPose(event);
  if (!pose) return `${what} refused: ${event.refused ?? 'no pose'}`;
  const n = event.best.matches.length;
  const where = `(${pose.position[0].toFixed(2)}, ${pose.position[1].toFixed(2)}), ` +
                `yaw ${pose.yaw.toFixed(2)} rad, score ${event.best.score.toFixed(2)}, ` +
                `${n} object${n === 1 ? '' : 's'}`;
  if (state === 'fused') return `${what} fused at ${where}`;
  const line = `${what}: ${state} at ${where}`;
  return event.refused ? `${line}; ${event.refused}` : line;
}
