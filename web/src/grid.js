// The session's ROS map_server occupancy grid (GET .../grid?part=yaml|image), drawn as the floor.
import * as THREE from 'three';

/** The fields of a map_server YAML that the floor needs. */
export function parseGridYaml(text) {
  const out = { resolution: 0, origin: [0, 0, 0], negate: 0, occupied_thresh: 0.65,
                free_thresh: 0.196 };
  for (const raw of text.split('\n')) {
    const line = raw.replace(/#.*/, '').trim();
    const colon = line.indexOf(':');
    if (colon < 0) continue;
    const key = line.slice(0, colon).trim();
    const value = line.slice(colon + 1).trim();
    if (key === 'origin') {
      out.origin = value.replace(/[[\]]/g, '').split(',').map(Number);
    } else if (key in out) {
      out[key] = Number(value);
    }
  }
  if (!(out.resolution > 0)) throw new Error('the grid YAML has no resolution');
  return out;
}

/** A binary PGM (P5, 8 bit): {width, height, pixels} with row 0 at the top of the image. */
export function parsePgm(buffer) {
  const bytes = new Uint8Array(buffer);
  const fields = [];
  let i = 0;
  while (fields.length < 4 && i < bytes.length) {
    if (bytes[i] === 0x23) {  // '#': a comment up to the end of the line
      while (i < bytes.length && bytes[i] !== 0x0a) ++i;
    } else if (bytes[i] <= 0x20) {
      ++i;
    } else {
      let token = '';
      while (i < bytes.length && bytes[i] > 0x20) token += String.fromCharCode(bytes[i++]);
      fields.push(token);
    }
  }
  const [magic, w, h, max] = fields;
  if (magic !== 'P5' || Number(max) > 255) throw new Error('the grid image is not an 8-bit PGM');
  const width = Number(w);
  const height = Number(h);
  const pixels = bytes.subarray(i + 1, i + 1 + width * height);
  if (pixels.length !== width * height) throw new Error('the grid image is truncated');
  return { width, height, pixels };
}

/**
 * A plane at z = 0 in the map frame showing the grid: free cells light, occupied dark, unknown
 * transparent, as map_server reads the image (trinary mode).
 */
export function gridFloor(yaml, pgm) {
  const { width, height, pixels } = pgm;
  const rgba = new Uint8Array(width * height * 4);
  for (let row = 0; row < height; ++row) {
    // Image row 0 is the grid's top (largest y); texture row 0 is the bottom.
    const src = (height - 1 - row) * width;
    for (let col = 0; col < width; ++col) {
      const value = pixels[src + col];
      const p = yaml.negate ? value / 255 : (255 - value) / 255;
      const o = (row * width + col) * 4;
      if (p > yaml.occupied_thresh) {
        rgba.set([60, 64, 72, 255], o);
      } else if (p < yaml.free_thresh) {
        rgba.set([228, 232, 238, 255], o);
      } else {
        rgba.set([150, 150, 160, 60], o);
      }
    }
  }
  const texture = new THREE.DataTexture(rgba, width, height, THREE.RGBAFormat);
  texture.magFilter = THREE.NearestFilter;
  texture.needsUpdate = true;
  const sizeX = width * yaml.resolution;
  const sizeY = height * yaml.resolution;
  const plane = new THREE.Mesh(
      new THREE.PlaneGeometry(sizeX, sizeY),
      new THREE.MeshBasicMaterial({ map: texture, transparent: true, depthWrite: false }));
  const [ox, oy, yaw] = yaml.origin;
  // The origin is the pose of the lower-left cell's corner; the plane is centred on its own.
  plane.rotation.z = yaw;
  const centre = new THREE.Vector3(sizeX / 2, sizeY / 2, 0).applyAxisAngle(
      new THREE.Vector3(0, 0, 1), yaw);
  plane.position.set(ox + centre.x, oy + centre.y, -0.002);
  plane.name = 'grid';
  plane.renderOrder = -1;
  return plane;
}
