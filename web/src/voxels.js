// The voxel map as the viewer draws it: one instanced draw call per class, fed by the binary
// pages of GET /v1/sessions/{id}/map?format=voxels and by the cells of "map" events.
import * as THREE from 'three';

const MAGIC = 'SMVX';
const RECORD_BYTES = 16;

// Cell keys as one exact JavaScript number: x and y in [-2^17, 2^17), z in [-2^16, 2^16) cells
// (53 bits), 6.5 km across and 3.2 km high at 5 cm cells.
const XY_HALF = 2 ** 17;
const Z_HALF = 2 ** 16;

export function packKey(kx, ky, kz) {
  if (kx < -XY_HALF || kx >= XY_HALF || ky < -XY_HALF || ky >= XY_HALF || kz < -Z_HALF ||
      kz >= Z_HALF) {
    return null;
  }
  return ((kx + XY_HALF) * 2 * XY_HALF + (ky + XY_HALF)) * 2 * Z_HALF + (kz + Z_HALF);
}

export function unpackKey(key) {
  const z = key % (2 * Z_HALF);
  const rest = (key - z) / (2 * Z_HALF);
  const y = rest % (2 * XY_HALF);
  const x = (rest - y) / (2 * XY_HALF);
  return [x - XY_HALF, y - XY_HALF, z - Z_HALF];
}

/**
 * Reads one page of the binary format (proto/openapi.yaml, format=voxels).
 * @returns {{header: object, keys: Int32Array, classes: Uint16Array, probabilities: Uint16Array}}
 * keys holds kx, ky, kz per cell; classes and probabilities hold 2 numbers per cell (class, p).
 */
export function decodeVoxelPage(buffer) {
  const view = new DataView(buffer);
  const magic = String.fromCharCode(...new Uint8Array(buffer, 0, 4));
  if (magic !== MAGIC) throw new Error(`not a semmap voxel page (magic "${magic}")`);
  const version = view.getUint32(4, true);
  if (version !== 1) throw new Error(`voxel page version ${version} is not supported`);
  const length = view.getUint32(8, true);
  const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 12, length)));
  const start = 12 + length;
  const cells = (buffer.byteLength - start) / RECORD_BYTES;
  if (cells !== header.cells) {
    throw new Error(`voxel page holds ${cells} cells, its header says ${header.cells}`);
  }
  // Every record is 4 int32 words: kx, ky, kz, then (class | p << 16) as two uint16.
  const words = new Int32Array(buffer, start, cells * 4);
  const halves = new Uint16Array(buffer, start, cells * 8);
  return { header, cells, words, halves };
}

// Lambert cubes moved by a per-instance offset: 12 bytes per voxel instead of a 64-byte matrix.
function voxelMaterial(colour) {
  const material = new THREE.MeshLambertMaterial({ color: colour });
  material.onBeforeCompile = (shader) => {
    shader.vertexShader = 'attribute vec3 offset;\n' +
        shader.vertexShader.replace('#include <begin_vertex>',
                                    '#include <begin_vertex>\n  transformed += offset;');
  };
  material.customProgramCacheKey = () => 'semmap-voxel-offset';
  return material;
}

// The cells of one class.
class ClassLayer {
  constructor(name, colour, id, cube) {
    this.name = name;
    this.colour = colour;
    this.id = id;
    this.cube = cube;
    this.count = 0;
    this.keys = new Float64Array(0);
    this.offsets = new Float32Array(0);
    this.material = voxelMaterial(colour);
    this.mesh = new THREE.Mesh(this.makeGeometry(1024), this.material);
    // Instances spread over the whole map: the cube's own bounds say nothing of them.
    this.mesh.frustumCulled = false;
    this.mesh.name = `voxels:${name}`;
    this.dirty = false;
  }

  makeGeometry(capacity) {
    const keys = new Float64Array(capacity);
    keys.set(this.keys.subarray(0, this.count));
    const offsets = new Float32Array(capacity * 3);
    offsets.set(this.offsets.subarray(0, this.count * 3));
    this.keys = keys;
    this.offsets = offsets;
    const geometry = new THREE.InstancedBufferGeometry();
    geometry.index = this.cube.index;
    geometry.setAttribute('position', this.cube.getAttribute('position'));
    geometry.setAttribute('normal', this.cube.getAttribute('normal'));
    const attribute = new THREE.InstancedBufferAttribute(offsets, 3);
    attribute.setUsage(THREE.DynamicDrawUsage);
    geometry.setAttribute('offset', attribute);
    geometry.instanceCount = this.count;
    return geometry;
  }

  reserve(count) {
    if (count <= this.keys.length) return;
    let capacity = Math.max(1024, this.keys.length);
    while (capacity < count) capacity *= 2;
    const old = this.mesh.geometry;
    this.mesh.geometry = this.makeGeometry(capacity);
    old.dispose();
  }

  // Appends a cell; returns its slot.
  push(key, x, y, z) {
    this.reserve(this.count + 1);
    const slot = this.count++;
    this.keys[slot] = key;
    this.offsets[slot * 3] = x;
    this.offsets[slot * 3 + 1] = y;
    this.offsets[slot * 3 + 2] = z;
    this.dirty = true;
    return slot;
  }

  // Removes the cell in `slot` by moving the last one into it; returns the moved key or null.
  removeSlot(slot) {
    const last = --this.count;
    this.dirty = true;
    if (slot === last) return null;
    this.keys[slot] = this.keys[last];
    this.offsets.copyWithin(slot * 3, last * 3, last * 3 + 3);
    return this.keys[slot];
  }

  // Hands the changed instances to the GPU before a render.
  flush() {
    if (!this.dirty) return;
    const geometry = this.mesh.geometry;
    geometry.instanceCount = this.count;
    const attribute = geometry.getAttribute('offset');
    attribute.clearUpdateRanges();
    attribute.addUpdateRange(0, this.count * 3);
    attribute.needsUpdate = true;
    this.dirty = false;
  }

  dispose() {
    this.mesh.geometry.dispose();
    this.material.dispose();
  }
}

// A class named by an event before its colour is known (the session's details give it).
const UNKNOWN_COLOUR = '#999999';

// Slot and layer of a cell in one number of the index: slot * kLayers + layer id.
const LAYERS = 4096;

/** Every drawn cell, by class; add `group` to the scene. */
export class VoxelMap {
  constructor() {
    this.group = new THREE.Group();
    this.group.name = 'voxels';
    this.layers = new Map();  // class name -> ClassLayer
    this.byId = [];
    this.index = new Map();  // packed key -> slot * LAYERS + layer id
    this.voxelM = 0;
    this.cube = null;
    this.skipped = 0;  // cells beyond the range packKey covers
  }

  clear() {
    for (const layer of this.layers.values()) {
      this.group.remove(layer.mesh);
      layer.dispose();
    }
    this.layers.clear();
    this.byId = [];
    this.index.clear();
    this.skipped = 0;
  }

  setVoxelSize(voxelM) {
    if (voxelM === this.voxelM) return;
    this.clear();
    this.voxelM = voxelM;
    if (this.cube) this.cube.dispose();
    // A little smaller than the cell, so that neighbouring cubes show their edges.
    this.cube = new THREE.BoxGeometry(voxelM * 0.92, voxelM * 0.92, voxelM * 0.92);
  }

  layer(name, colour) {
    let layer = this.layers.get(name);
    if (!layer) {
      if (this.byId.length >= LAYERS) throw new Error(`more than ${LAYERS} classes`);
      layer = new ClassLayer(name, colour ?? UNKNOWN_COLOUR, this.byId.length, this.cube);
      this.layers.set(name, layer);
      this.byId.push(layer);
      this.group.add(layer.mesh);
    } else if (colour && colour !== layer.colour) {
      layer.colour = colour;
      layer.material.color.set(colour);
    }
    return layer;
  }

  // Sets cell (kx, ky, kz) to class `name`.
  set(kx, ky, kz, name, colour) {
    const key = packKey(kx, ky, kz);
    if (key === null) {
      ++this.skipped;
      return;
    }
    const layer = this.layer(name, colour);
    const code = this.index.get(key);
    if (code !== undefined) {
      if (code % LAYERS === layer.id) return;
      this.removeCode(key, code);
    }
    const v = this.voxelM;
    const slot = layer.push(key, (kx + 0.5) * v, (ky + 0.5) * v, (kz + 0.5) * v);
    this.index.set(key, slot * LAYERS + layer.id);
  }

  remove(kx, ky, kz) {
    const key = packKey(kx, ky, kz);
    if (key === null) return;
    const code = this.index.get(key);
    if (code !== undefined) this.removeCode(key, code);
  }

  removeCode(key, code) {
    const layer = this.byId[code % LAYERS];
    const slot = Math.floor(code / LAYERS);
    this.index.delete(key);
    const moved = layer.removeSlot(slot);
    if (moved !== null) this.index.set(moved, slot * LAYERS + layer.id);
  }

  /** Adds a decoded page (decodeVoxelPage). */
  addPage(page) {
    const { header, cells, words, halves } = page;
    this.setVoxelSize(header.voxel_m);
    const layers = header.classes.map((c) => this.layer(c.name, c.colour));
    const counts = new Array(layers.length).fill(0);
    for (let i = 0; i < cells; ++i) ++counts[halves[i * 8 + 6]];
    layers.forEach((layer, i) => layer.reserve(layer.count + counts[i]));
    for (let i = 0; i < cells; ++i) {
      const c = header.classes[halves[i * 8 + 6]];
      this.set(words[i * 4], words[i * 4 + 1], words[i * 4 + 2], c.name, c.colour);
    }
  }

  /** Applies the "set" and "removed" cells of a map event. */
  applyEvent(event, colours) {
    if (event.voxel_m !== undefined) this.setVoxelSize(event.voxel_m);
    for (const [kx, ky, kz, name] of event.set ?? []) this.set(kx, ky, kz, name, colours(name));
    for (const [kx, ky, kz] of event.removed ?? []) this.remove(kx, ky, kz);
  }

  setVisible(name, visible) {
    const layer = this.layers.get(name);
    if (layer) layer.mesh.visible = visible;
  }

  isVisible(name) {
    const layer = this.layers.get(name);
    return layer ? layer.mesh.visible : true;
  }

  /** The class of the drawn (visible) cell, or null. */
  visibleClassAt(kx, ky, kz) {
    const key = packKey(kx, ky, kz);
    const code = key === null ? undefined : this.index.get(key);
    if (code === undefined) return null;
    const layer = this.byId[code % LAYERS];
    return layer.mesh.visible ? layer.name : null;
  }

  /** Cells per class, as drawn at the next render. */
  counts() {
    const out = {};
    for (const [name, layer] of this.layers) if (layer.count > 0) out[name] = layer.count;
    return out;
  }

  /** Instances per class as the last flush handed them to the GPU. */
  drawnCounts() {
    const out = {};
    for (const [name, layer] of this.layers) {
      const n = layer.mesh.geometry.instanceCount;
      if (n > 0) out[name] = n;
    }
    return out;
  }

  flush() {
    for (const layer of this.layers.values()) layer.flush();
  }

  /** Bounds of every cell (for framing the camera), or null when empty. */
  bounds() {
    const box = new THREE.Box3();
    for (const layer of this.layers.values()) {
      const o = layer.offsets;
      for (let i = 0; i < layer.count * 3; i += 3) {
        box.expandByPoint(new THREE.Vector3(o[i], o[i + 1], o[i + 2]));
      }
    }
    return box.isEmpty() ? null : box;
  }
}

