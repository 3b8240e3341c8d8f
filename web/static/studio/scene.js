/* The studio's and the show builder's 3D view (three.js 0.187.0, vendored).
 *
 * Showlab's world is x east, y north, z up (metres); three.js is y up, so a point (x, y, z)
 * is drawn at (x, z, -y): the default camera stands south of the sky canvas, where the
 * audience is, and looks north at it. Drones are round glowing sprites in their LED colour;
 * drones "at fault" (closer than the spacing) get a red ring and a red line to the neighbour
 * they are too close to. The canvas carries data-drones (how many are drawn) and
 * data-faults (how many are marked) for tests and assistive text.
 */
import * as THREE from "../vendor/three-0.187.0/three.module.js";
import { OrbitControls } from "../vendor/three-0.187.0/controls/OrbitControls.js";

function sprite(draw) {
  const canvas = document.createElement("canvas");
  canvas.width = canvas.height = 64;
  draw(canvas.getContext("2d"));
  const texture = new THREE.CanvasTexture(canvas);
  texture.colorSpace = THREE.SRGBColorSpace;
  return texture;
}

const GLOW = sprite((g) => {
  const grad = g.createRadialGradient(32, 32, 0, 32, 32, 32);
  grad.addColorStop(0, "rgba(255,255,255,1)");
  grad.addColorStop(0.3, "rgba(255,255,255,1)");
  grad.addColorStop(0.5, "rgba(255,255,255,0.45)");
  grad.addColorStop(1, "rgba(255,255,255,0)");
  g.fillStyle = grad;
  g.fillRect(0, 0, 64, 64);
});

const RING = sprite((g) => {
  g.strokeStyle = "rgba(255,70,60,1)";
  g.lineWidth = 7;
  g.beginPath();
  g.arc(32, 32, 26, 0, 2 * Math.PI);
  g.stroke();
});

const toThree = (x, y, z) => [x, z, -y];

export class DroneScene {
  constructor(container) {
    this.container = container;
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.renderer.domElement.setAttribute("role", "img");
    this.renderer.domElement.setAttribute("aria-label", container.dataset.label || "3D view of the drones");
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x0b1024);
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.1, 5000);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = true;
    const grid = new THREE.GridHelper(200, 40, 0x3a4a7a, 0x1c2748);
    this.scene.add(grid);
    this.drones = this._points(GLOW, 2.4, true);
    this.faults = this._points(RING, 4.0, false);
    this.lines = new THREE.LineSegments(new THREE.BufferGeometry(),
      new THREE.LineBasicMaterial({ color: 0xff463c }));
    this.scene.add(this.drones, this.faults, this.lines);
    this.framed = false;
    new ResizeObserver(() => this._resize()).observe(container);
    this._resize();
    const loop = () => {
      this.controls.update();
      this.renderer.render(this.scene, this.camera);
      requestAnimationFrame(loop);
    };
    loop();
  }

  _points(texture, size, colored) {
    const material = new THREE.PointsMaterial({
      size, map: texture, transparent: true, depthWrite: false, sizeAttenuation: true,
      vertexColors: colored, color: colored ? 0xffffff : 0xff463c,
      blending: colored ? THREE.AdditiveBlending : THREE.NormalBlending,
    });
    return new THREE.Points(new THREE.BufferGeometry(), material);
  }

  _resize() {
    const width = this.container.clientWidth || 600;
    const height = this.container.clientHeight || 420;
    this.renderer.setSize(width, height, false);
    this.renderer.domElement.style.width = "100%";
    this.renderer.domElement.style.height = "100%";
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
  }

  /* Drones at ``points`` [[x,y,z], ...] in ``colors`` [[r,g,b], ...] (0..255); ``problems``
   * [{drone, nearest}] are marked. Frames the camera on the first call or when ``reframe``. */
  show(points, colors, problems = [], reframe = false) {
    const n = points.length;
    const pos = new Float32Array(n * 3);
    const col = new Float32Array(n * 3);
    const c = new THREE.Color();
    points.forEach(([x, y, z], i) => pos.set(toThree(x, y, z), 3 * i));
    colors.forEach(([r, g, b], i) => {
      c.setRGB(r / 255, g / 255, b / 255, THREE.SRGBColorSpace);
      col.set([c.r, c.g, c.b], 3 * i);
    });
    this._set(this.drones.geometry, pos, col);
    const ring = new Float32Array(problems.length * 3);
    const seg = new Float32Array(problems.length * 6);
    problems.forEach((p, k) => {
      ring.set(pos.subarray(3 * p.drone, 3 * p.drone + 3), 3 * k);
      seg.set(pos.subarray(3 * p.drone, 3 * p.drone + 3), 6 * k);
      seg.set(pos.subarray(3 * p.nearest, 3 * p.nearest + 3), 6 * k + 3);
    });
    this._set(this.faults.geometry, ring);
    this._set(this.lines.geometry, seg);
    const canvas = this.renderer.domElement;
    canvas.dataset.drones = String(n);
    canvas.dataset.faults = String(problems.length);
    if (n && (reframe || this._moved(pos))) this.frame(pos);
  }

  /* Whether the drones at ``pos`` left the framed box: a new size (30 %) or place. */
  _moved(pos) {
    if (!this.framed) return true;
    const box = new THREE.Box3().setFromBufferAttribute(new THREE.BufferAttribute(pos, 3));
    const size = Math.max(box.getSize(new THREE.Vector3()).length(), 8);
    const shift = box.getCenter(new THREE.Vector3()).distanceTo(this.framedCentre);
    return Math.abs(size / this.framedSize - 1) > 0.3 || shift > 0.3 * this.framedSize;
  }

  /* One frame of a played show: ``pos`` Float32Array (N*3, Showlab axes), ``led`` (N*3);
   * the drones of ``pair`` ([i, j], e.g. a hotspot) ringed and joined in red. */
  frameAt(pos, led, pair = null) {
    const n = pos.length / 3;
    const p = this.drones.geometry.getAttribute("position");
    const k = this.drones.geometry.getAttribute("color");
    if (!p || p.count !== n) {
      this._set(this.drones.geometry, new Float32Array(n * 3), new Float32Array(n * 3));
      this.renderer.domElement.dataset.drones = String(n);
      this.renderer.domElement.dataset.faults = "0";
      return this.frameAt(pos, led, pair);
    }
    const c = new THREE.Color();
    for (let i = 0; i < n; i++) {
      p.setXYZ(i, pos[3 * i], pos[3 * i + 2], -pos[3 * i + 1]);
      c.setRGB(led[3 * i] / 255, led[3 * i + 1] / 255, led[3 * i + 2] / 255, THREE.SRGBColorSpace);
      k.setXYZ(i, c.r, c.g, c.b);
    }
    p.needsUpdate = true;
    k.needsUpdate = true;
    this.drones.geometry.computeBoundingSphere();
    const marked = pair ? pair.flatMap((i) => toThree(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2])) : [];
    this._set(this.faults.geometry, new Float32Array(marked));
    this._set(this.lines.geometry, new Float32Array(marked));
    this.renderer.domElement.dataset.faults = String(marked.length / 3);
  }

  _set(geometry, pos, col) {
    geometry.setAttribute("position", new THREE.BufferAttribute(pos, 3));
    if (col) geometry.setAttribute("color", new THREE.BufferAttribute(col, 3));
    geometry.computeBoundingSphere();
  }

  /* Frame the drones at ``pos`` (Float32Array N*3, Showlab axes). */
  frameOn(pos) {
    const out = new Float32Array(pos.length);
    for (let i = 0; i < pos.length; i += 3) out.set(toThree(pos[i], pos[i + 1], pos[i + 2]), i);
    this.frame(out);
  }

  /* Look at the box of ``pos`` (three.js axes) from the audience side, a little above. */
  frame(pos) {
    const box = new THREE.Box3().setFromBufferAttribute(new THREE.BufferAttribute(pos, 3));
    const centre = box.getCenter(new THREE.Vector3());
    const size = Math.max(box.getSize(new THREE.Vector3()).length(), 8);
    this.controls.target.copy(centre);
    this.camera.position.set(centre.x + size * 0.2, centre.y + size * 0.25, centre.z + size * 1.1);
    this.camera.near = size / 200;
    this.camera.far = size * 50;
    this.camera.updateProjectionMatrix();
    this.controls.update();
    this.framed = true;
    this.framedSize = size;
    this.framedCentre = centre;
  }
}
