// The 3D view: the map frame is z-up (REP 103), metres. Draws the voxels, the trajectory, the
// robot, the floor, the session's regions, the selected object's box, the nearest answer with
// its goal arrow, and the objects and goal of an asked phrase.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { LineMaterial } from 'three/addons/lines/LineMaterial.js';
import { LineSegments2 } from 'three/addons/lines/LineSegments2.js';
import { LineSegmentsGeometry } from 'three/addons/lines/LineSegmentsGeometry.js';

import { VoxelMap } from './voxels.js';

const UP = new THREE.Vector3(0, 0, 1);
// Regions: outlines just above their floor, so that the grid's plane does not hide them.
const REGION_COLOUR = '#8250df';
const REGION_LIFT_M = 0.015;
// The 12 edges of a box as pairs of corner indices (corner bit 0: x, bit 1: y, bit 2: z).
const BOX_EDGES = [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7],
                   [0, 4], [1, 5], [2, 6], [3, 7]];

export class MapView {
  constructor(canvas) {
    // preserveDrawingBuffer: screenshots of the canvas show what is drawn.
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true,
                                              preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color('#f4f5f7');
    this.camera = new THREE.PerspectiveCamera(50, 1, 0.02, 500);
    this.camera.up.copy(UP);
    this.camera.position.set(-4, -5, 4);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.target.set(0, 0, 0.5);
    this.controls.addEventListener('change', () => this.requestRender());

    this.scene.add(new THREE.HemisphereLight('#ffffff', '#888899', 2.2));
    const sun = new THREE.DirectionalLight('#ffffff', 1.6);
    sun.position.set(3, -2, 6);
    this.scene.add(sun);

    this.floorGrid = new THREE.GridHelper(20, 40, '#c5c9d0', '#dde0e5');
    this.floorGrid.rotation.x = Math.PI / 2;  // GridHelper lies in x-z
    this.scene.add(this.floorGrid);
    this.scene.add(new THREE.AxesHelper(0.5));

    this.voxels = new VoxelMap();
    this.scene.add(this.voxels.group);

    this.trajectory = new THREE.Line(new THREE.BufferGeometry(),
                                     new THREE.LineBasicMaterial({ color: '#1f6feb' }));
    this.trajectory.frustumCulled = false;
    this.scene.add(this.trajectory);
    this.robot = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 0.4,
                                       '#1f6feb', 0.15, 0.1);
    this.robot.visible = false;
    this.scene.add(this.robot);

    this.grid = null;
    this.overlays = new THREE.Group();  // selection, nearest answer, goal, start, asked phrase
    this.scene.add(this.overlays);
    this.regions = new THREE.Group();  // one outline and one label per region
    this.scene.add(this.regions);
    // Fat-line materials (the answer's boxes) need the canvas size in pixels.
    this.lineMaterials = new Set();

    this.renderPending = false;
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
  }

  resize() {
    const canvas = this.renderer.domElement;
    const w = canvas.clientWidth;
    const h = canvas.clientHeight;
    if (w === 0 || h === 0) return;
    this.renderer.setSize(w, h, false);
    for (const m of this.lineMaterials) m.resolution.set(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  requestRender() {
    if (this.renderPending) return;
    this.renderPending = true;
    requestAnimationFrame(() => {
      this.renderPending = false;
      this.render();
    });
  }

  render() {
    this.voxels.flush();
    this.renderer.render(this.scene, this.camera);
    this.lastDrawCalls = this.renderer.info.render.calls;
  }

  /** Poses as [{translation, rotation}] in the map frame. */
  setTrajectory(poses) {
    const points = poses.map((p) => new THREE.Vector3(p.translation[0], p.translation[1],
                                                      p.translation[2] + 0.01));
    this.trajectory.geometry.dispose();
    this.trajectory.geometry = new THREE.BufferGeometry().setFromPoints(points);
    const last = poses[poses.length - 1];
    this.robot.visible = Boolean(last);
    if (last) {
      const q = new THREE.Quaternion(...last.rotation);
      this.robot.position.set(...last.translation);
      this.robot.setDirection(new THREE.Vector3(1, 0, 0).applyQuaternion(q));
    }
    this.requestRender();
  }

  setGrid(mesh) {
    if (this.grid) {
      this.scene.remove(this.grid);
      this.grid.geometry.dispose();
      this.grid.material.map.dispose();
      this.grid.material.dispose();
    }
    this.grid = mesh;
    if (mesh) this.scene.add(mesh);
    this.floorGrid.visible = !mesh;
    this.requestRender();
  }

  clearOverlays(tag) {
    for (const child of [...this.overlays.children]) {
      if (child.userData.tag !== tag) continue;
      this.overlays.remove(child);
      this.dispose(child);
    }
    this.requestRender();
  }

  dispose(object) {
    object.traverse((o) => {
      o.geometry?.dispose();
      if (o.material) {
        this.lineMaterials.delete(o.material);
        o.material.map?.dispose();
        o.material.dispose();
      }
    });
  }

  /**
   * The session's regions [{name, polygon: [[x, y], ...], floor_z_m?}] as closed outlines on
   * their floor (z = floor_z_m, else 0), each labelled with its name at its vertices' mean.
   */
  setRegions(regions) {
    for (const child of [...this.regions.children]) {
      this.regions.remove(child);
      this.dispose(child);
    }
    for (const r of regions) {
      const z = (r.floor_z_m ?? 0) + REGION_LIFT_M;
      const points = r.polygon.map(([x, y]) => new THREE.Vector3(x, y, z));
      const outline = new THREE.LineLoop(new THREE.BufferGeometry().setFromPoints(points),
                                         new THREE.LineBasicMaterial({ color: REGION_COLOUR }));
      outline.userData = { region: r.name, kind: 'outline' };
      this.regions.add(outline);
      const label = textSprite(r.name, REGION_COLOUR);
      const n = Math.max(points.length, 1);
      label.position.set(points.reduce((a, p) => a + p.x, 0) / n,
                         points.reduce((a, p) => a + p.y, 0) / n, z + 0.05);
      label.userData = { region: r.name, kind: 'label' };
      this.regions.add(label);
    }
    this.requestRender();
  }

  /** The outlines drawn: [{name, points: [[x, y, z], ...]}], read back from their geometry. */
  regionOutlines() {
    return this.regions.children.filter((c) => c.userData.kind === 'outline').map((c) => {
      const a = c.geometry.getAttribute('position');
      const points = [];
      for (let i = 0; i < a.count; ++i) points.push([a.getX(i), a.getY(i), a.getZ(i)]);
      return { name: c.userData.region, points };
    });
  }

  /** The names of the regions drawn, in the order given. */
  regionNames() {
    return this.regions.children.filter((c) => c.userData.kind === 'outline')
        .map((c) => c.userData.region);
  }

  /**
   * Outlines boxes [{id, box: {min, max}}] under `tag` with lines `width` pixels wide (fat
   * lines: WebGL draws plain lines one pixel wide whatever their linewidth), replacing that
   * tag's outlines.
   */
  showFatBoxes(tag, items, colour, width) {
    this.clearOverlays(tag);
    for (const { id, box } of items) {
      const corners = [];
      for (let c = 0; c < 8; ++c) {
        corners.push([(c & 1) ? box.max[0] : box.min[0], (c & 2) ? box.max[1] : box.min[1],
                      (c & 4) ? box.max[2] : box.min[2]]);
      }
      const positions = BOX_EDGES.flatMap(([a, b]) => [...corners[a], ...corners[b]]);
      const material = new LineMaterial({ color: colour, linewidth: width });
      material.resolution.copy(this.renderer.getSize(new THREE.Vector2()));
      this.lineMaterials.add(material);
      const lines = new LineSegments2(new LineSegmentsGeometry().setPositions(positions),
                                      material);
      lines.userData = { tag, object: id };
      this.overlays.add(lines);
    }
    this.requestRender();
  }

  /** A closed polygon [[x, y], ...] at height z (m) under `tag`, `width` pixels wide. */
  showFatLoop(tag, polygon, z, colour, width) {
    this.clearOverlays(tag);
    const positions = [];
    polygon.forEach(([x, y], i) => {
      const [nx, ny] = polygon[(i + 1) % polygon.length];
      positions.push(x, y, z + REGION_LIFT_M, nx, ny, z + REGION_LIFT_M);
    });
    const material = new LineMaterial({ color: colour, linewidth: width });
    material.resolution.copy(this.renderer.getSize(new THREE.Vector2()));
    this.lineMaterials.add(material);
    const lines = new LineSegments2(new LineSegmentsGeometry().setPositions(positions), material);
    lines.userData = { tag };
    this.overlays.add(lines);
    this.requestRender();
  }

  /** The ids of the objects outlined under `tag`. */
  overlayObjects(tag) {
    return this.overlays.children.filter((c) => c.userData.tag === tag)
        .map((c) => c.userData.object);
  }

  /**
   * A goal pose under `tag`: a disc marker at its position on the floor and an arrow along its
   * yaw (rad, about z from the map's x axis).
   */
  showPose(tag, position, yaw, colour) {
    this.clearOverlays(tag);
    const group = new THREE.Group();
    group.userData = { tag, pose: { x: position[0], y: position[1], yaw } };
    const marker = new THREE.Mesh(new THREE.CylinderGeometry(0.12, 0.12, 0.02, 32),
                                  new THREE.MeshBasicMaterial({ color: colour }));
    marker.rotation.x = Math.PI / 2;  // the cylinder's axis along z
    marker.position.set(position[0], position[1], 0.01);
    group.add(marker);
    group.add(new THREE.ArrowHelper(new THREE.Vector3(Math.cos(yaw), Math.sin(yaw), 0),
                                    new THREE.Vector3(position[0], position[1], 0.03), 0.6,
                                    colour, 0.2, 0.14));
    this.overlays.add(group);
    this.requestRender();
  }

  /**
   * The pose drawn under `tag` as {x, y, yaw}: the marker's position and the arrow's heading,
   * read back from the scene; null when there is none.
   */
  drawnPose(tag) {
    const group = this.overlays.children.find((c) => c.userData.tag === tag);
    if (!group) return null;
    const marker = group.children.find((c) => c.isMesh);
    const arrow = group.children.find((c) => c instanceof THREE.ArrowHelper);
    // ArrowHelper turns +y onto its direction.
    const direction = new THREE.Vector3(0, 1, 0).applyQuaternion(arrow.quaternion);
    return { x: marker.position.x, y: marker.position.y,
             yaw: Math.atan2(direction.y, direction.x) };
  }

  /** Outlines a box {min, max} (map frame) under `tag`, replacing that tag's outlines. */
  showBox(tag, box, colour, width = 1) {
    this.clearOverlays(tag);
    const b = new THREE.Box3(new THREE.Vector3(...box.min), new THREE.Vector3(...box.max));
    const helper = new THREE.Box3Helper(b, colour);
    helper.material.linewidth = width;
    helper.userData.tag = tag;
    this.overlays.add(helper);
    this.requestRender();
  }

  /** The nearest answer: a line from the start to the object and a marker at the start. */
  showNearest(from, to, colour) {
    this.clearOverlays('nearest-line');
    const line = new THREE.Line(
        new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(...from),
                                                  new THREE.Vector3(...to)]),
        new THREE.LineDashedMaterial({ color: colour, dashSize: 0.1, gapSize: 0.05 }));
    line.computeLineDistances();
    line.userData.tag = 'nearest-line';
    this.overlays.add(line);
    this.requestRender();
  }

  showStart(point) {
    this.clearOverlays('start');
    const marker = new THREE.Mesh(new THREE.SphereGeometry(0.06, 16, 12),
                                  new THREE.MeshBasicMaterial({ color: '#e36209' }));
    marker.position.set(...point);
    marker.userData.tag = 'start';
    this.overlays.add(marker);
    this.requestRender();
  }

  /** The goal pose: an arrow on the floor along its yaw. */
  showGoal(position, yaw) {
    this.clearOverlays('goal');
    const arrow = new THREE.ArrowHelper(new THREE.Vector3(Math.cos(yaw), Math.sin(yaw), 0),
                                        new THREE.Vector3(position[0], position[1], 0.02), 0.5,
                                        '#2da44e', 0.18, 0.12);
    arrow.userData.tag = 'goal';
    this.overlays.add(arrow);
    this.requestRender();
  }

  /** Points the camera at a box {min, max} from its current direction. */
  frame(box) {
    const b = new THREE.Box3(new THREE.Vector3(...box.min), new THREE.Vector3(...box.max));
    const centre = b.getCenter(new THREE.Vector3());
    const radius = Math.max(b.getSize(new THREE.Vector3()).length() / 2, 0.2);
    const direction = this.camera.position.clone().sub(this.controls.target).normalize();
    const distance = radius / Math.sin(THREE.MathUtils.degToRad(this.camera.fov / 2)) * 1.2;
    this.controls.target.copy(centre);
    this.camera.position.copy(centre).addScaledVector(direction, distance);
    this.controls.update();
    this.requestRender();
  }

  frameAll() {
    const b = this.voxels.bounds();
    if (b) this.frame({ min: b.min.toArray(), max: b.max.toArray() });
  }

  /**
   * What a click at client pixel (x, y) hits: the first visible voxel along the ray (walked cell
   * by cell), else the floor z = 0. {point, cls} or null.
   */
  pick(clientX, clientY) {
    const rect = this.renderer.domElement.getBoundingClientRect();
    const ndc = new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1,
                                  -((clientY - rect.top) / rect.height) * 2 + 1);
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, this.camera);
    const { origin, direction } = ray.ray;
    const floorT = direction.z < 0 ? -origin.z / direction.z : Infinity;
    const v = this.voxels.voxelM;
    if (v > 0) {
      const hit = this.walk(origin, direction, Math.min(floorT + v, 200));
      if (hit) return hit;
    }
    if (floorT === Infinity) return null;
    return { point: origin.clone().addScaledVector(direction, floorT).toArray(), cls: null };
  }

  // Amanatides-Woo traversal of the voxel grid from `origin` along `dir` up to `maxT` metres.
  walk(origin, dir, maxT) {
    const v = this.voxels.voxelM;
    const cell = [0, 1, 2].map((i) => Math.floor(origin.getComponent(i) / v));
    const step = [0, 1, 2].map((i) => Math.sign(dir.getComponent(i)));
    const tMax = [0, 1, 2].map((i) => {
      const d = dir.getComponent(i);
      if (d === 0) return Infinity;
      const boundary = (cell[i] + (d > 0 ? 1 : 0)) * v;
      return (boundary - origin.getComponent(i)) / d;
    });
    const tDelta = [0, 1, 2].map((i) => {
      const d = dir.getComponent(i);
      return d === 0 ? Infinity : v / Math.abs(d);
    });
    let t = 0;
    while (t <= maxT) {
      const cls = this.voxels.visibleClassAt(cell[0], cell[1], cell[2]);
      if (cls) return { point: cell.map((k) => (k + 0.5) * v), cls, key: [...cell] };
      const axis = tMax[0] < tMax[1] ? (tMax[0] < tMax[2] ? 0 : 2) : (tMax[1] < tMax[2] ? 1 : 2);
      t = tMax[axis];
      tMax[axis] += tDelta[axis];
      cell[axis] += step[axis];
    }
    return null;
  }
}

// A label that always faces the camera and keeps its size on screen: the text drawn into a
// canvas texture.
function textSprite(text, colour) {
  const canvas = document.createElement('canvas');
  const ctx = canvas.getContext('2d');
  const font = '600 32px system-ui, sans-serif';
  ctx.font = font;
  const width = Math.ceil(ctx.measureText(text).width) + 16;
  canvas.width = width;
  canvas.height = 44;
  ctx.font = font;
  ctx.fillStyle = 'rgba(255, 255, 255, 0.8)';
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  ctx.fillStyle = colour;
  ctx.textBaseline = 'middle';
  ctx.fillText(text, 8, canvas.height / 2);
  const texture = new THREE.CanvasTexture(canvas);
  texture.colorSpace = THREE.SRGBColorSpace;
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: texture, depthTest: false,
                                                             sizeAttenuation: false }));
  const h = 0.035;  // of the view's height
  sprite.scale.set(h * canvas.width / canvas.height, h, 1);
  sprite.renderOrder = 10;
  return sprite;
}
