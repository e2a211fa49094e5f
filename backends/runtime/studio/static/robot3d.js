// The robot in 3D: three.js with urdf-loader (vendored), meshes fetched through the
// service with the same token as every other call.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { STLLoader } from 'three/examples/jsm/loaders/STLLoader.js';
import { ColladaLoader } from 'three/examples/jsm/loaders/ColladaLoader.js';
import URDFLoader from './vendor/urdf-loader/src/URDFLoader.js';
import { askToken, headers } from './api.js';

// A software GL (SwiftShader, llvmpipe) pays mostly per draw call: a robot of 20 links drawn
// as 20 meshes costs 20 calls a frame. ``onePiece`` draws it in one: every shown mesh's
// triangles, placed in its link's frame, in one geometry whose vertices carry their link's
// number; the vertex shader places each with its link's world matrix (an array of uniforms,
// read from the links as three.js updates them: no per-frame work here). Uniforms, not a
// skinned mesh: three.js skins from a bone texture, re-uploaded every frame, and a software GL
// stalls on that upload (half the frame rate, measured). At most LINKS links per piece (the
// uniform space a GL guarantees); a robot with more is drawn in several pieces.
const LINKS = 48;
// A software GL's cost also grows with the triangles (measured: half of Pepper's 5.5k took
// ~40 % of the robot's frame time off). urdf-loader makes every sphere 30x30 and every cylinder
// a 30-gon; here a primitive gets segments by its size in the robot (200 x its radius over the
// robot's bounding-box diagonal, 8 to 24: Pepper's head 14, a hand 8), which looks the same at the size the view shows them.
function coarser(o, size) {
  const t = o.geometry.type;
  if (t !== 'SphereGeometry' && t !== 'CylinderGeometry') return null;
  const r = Math.max(Math.abs(o.scale.x), Math.abs(t === 'SphereGeometry' ? o.scale.y : o.scale.z));
  const n = Math.min(Math.max(Math.round(200 * r / Math.max(size, 1e-6)), 8), 24);
  return t === 'SphereGeometry' ? new THREE.SphereGeometry(1, n, Math.max(Math.round(n * 2 / 3), 6))
    : new THREE.CylinderGeometry(1, 1, 1, n);
}
function shown(o, root) {
  for (let p = o; p && p !== root; p = p.parent) if (!p.visible) return false;
  return true;
}
function linkOf(o) {
  let p = o.parent;
  while (p && !p.isURDFLink) p = p.parent;
  return p;
}
/** The shown meshes of ``robot`` as [geometry in its link's frame, link] (the meshes are hidden). */
function partsOf(robot) {
  robot.updateMatrixWorld(true);
  const size = new THREE.Box3().setFromObject(robot).getSize(new THREE.Vector3()).length();
  const parts = [];
  robot.traverse((o) => {
    if (!o.isMesh || !shown(o, robot)) return;
    const link = linkOf(o) || robot;
    const g = coarser(o, size) || o.geometry.clone();
    g.applyMatrix4(new THREE.Matrix4().copy(link.matrixWorld).invert().multiply(o.matrixWorld));
    if (!g.attributes.normal) g.computeVertexNormals();
    parts.push([g, link]);
    o.visible = false;  // drawn by a piece from now on
  });
  return parts;
}
function piece(parts, links, material) {
  let nv = 0, ni = 0;
  for (const [g] of parts) { nv += g.attributes.position.count; ni += g.index ? g.index.count : g.attributes.position.count; }
  const pos = new Float32Array(nv * 3), nor = new Float32Array(nv * 3), idx = new Uint32Array(ni), lk = new Float32Array(nv);
  let v = 0, i = 0;
  for (const [g, link] of parts) {
    const n = g.attributes.position.count, P = g.attributes.position, N = g.attributes.normal, l = links.indexOf(link);
    for (let k = 0; k < n; k++) {
      const q = v + k;
      pos[3 * q] = P.getX(k); pos[3 * q + 1] = P.getY(k); pos[3 * q + 2] = P.getZ(k);
      nor[3 * q] = N.getX(k); nor[3 * q + 1] = N.getY(k); nor[3 * q + 2] = N.getZ(k);
      lk[q] = l;
    }
    if (g.index) for (let k = 0; k < g.index.count; k++) idx[i++] = v + g.index.getX(k);
    else for (let k = 0; k < n; k++) idx[i++] = v + k;
    v += n;
    g.dispose();
  }
  const geom = new THREE.BufferGeometry();
  geom.setAttribute('position', new THREE.BufferAttribute(pos, 3));
  geom.setAttribute('normal', new THREE.BufferAttribute(nor, 3));
  geom.setAttribute('link', new THREE.BufferAttribute(lk, 1));
  geom.setIndex(new THREE.BufferAttribute(idx, 1));
  const mat = material.clone();
  const uniforms = { links: { value: links.map((l) => l.matrixWorld) } };  // the links' own matrices, kept current by three.js
  mat.onBeforeCompile = (shader) => {
    shader.uniforms.links = uniforms.links;
    shader.vertexShader = shader.vertexShader
      .replace('#include <common>', `#include <common>\nattribute float link;\nuniform mat4 links[${links.length}];`)
      .replace('#include <beginnormal_vertex>', '#include <beginnormal_vertex>\nobjectNormal = mat3(links[int(link)]) * objectNormal;')
      .replace('#include <begin_vertex>', '#include <begin_vertex>\ntransformed = (links[int(link)] * vec4(transformed, 1.0)).xyz;');
  };
  mat.customProgramCacheKey = () => `laban-links-${links.length}`;
  const mesh = new THREE.Mesh(geom, mat);
  mesh.frustumCulled = false;  // the links move it: its geometry's bounds are not where it is
  return mesh;
}
/** The shown meshes of ``robot`` as few meshes (one for up to LINKS links), in world coordinates. */
export function onePiece(robot, material) {
  const parts = partsOf(robot), links = [...new Set(parts.map(([, l]) => l))];
  const group = new THREE.Group();
  for (let k = 0; k < links.length; k += LINKS) {
    const ls = links.slice(k, k + LINKS);
    group.add(piece(parts.filter(([, l]) => ls.includes(l)), ls, material));
  }
  return group;
}

export class RobotView {
  constructor(el) {
    this.el = el;
    // No antialiasing and a pixel ratio of 1: a software GL (SwiftShader, llvmpipe) keeps the frame rate;
    // an opaque canvas (the scene has a background): the page's compositor draws it without blending
    // (three.js asks for an alpha channel whatever its options say: the context is made here)
    const canvas = document.createElement('canvas');
    const attrs = { alpha: false, antialias: false, depth: true, stencil: false, powerPreference: 'high-performance' };
    this.renderer = new THREE.WebGLRenderer({ canvas, context: canvas.getContext('webgl2', attrs), antialias: false });
    this.renderer.setPixelRatio(1);
    el.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xe9eef2);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.01, 50);
    this.camera.position.set(1.6, 0.9, 1.2);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', () => { this.dirty = true; });
    this.controls.target.set(0, 0.6, 0);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8899aa, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(2, 4, 3);
    this.scene.add(sun);
    this.grid = new THREE.GridHelper(4, 20, 0x9999aa, 0xccccdd);
    this.scene.add(this.grid);
    this.robot = null;
    new ResizeObserver(() => this.resize()).observe(el);
    this.resize();
  }
  resize() {
    const w = this.el.clientWidth || 400, h = this.el.clientHeight || 300;
    this.renderer.setSize(w, h, false);
    this.renderer.domElement.style.width = '100%';
    this.renderer.domElement.style.height = '100%';
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }
  async load(name) {
    const manager = new THREE.LoadingManager();
    const loader = new URDFLoader(manager);
    loader.parseCollision = true;  // laban's own URDFs carry collision primitives only
    loader.loadMeshCb = (path, mgr, done) => {
      fetch(path, { headers: headers() }).then((r) => r.arrayBuffer()).then((buf) => {
        const low = path.toLowerCase();
        if (low.endsWith('.stl')) {
          const geom = new STLLoader().parse(buf);
          done(new THREE.Mesh(geom, new THREE.MeshPhongMaterial({ color: 0xdddddd })));
        } else if (low.endsWith('.dae')) {
          done(new ColladaLoader().parse(new TextDecoder().decode(buf), path).scene);
        } else {
          done(null, new Error(`unsupported mesh ${path}`));
        }
      }).catch((e) => done(null, e));
    };
    const url = `/v1/robots/${encodeURIComponent(name)}/urdf`;
    const used = headers().Authorization;
    let res = await fetch(url, { headers: headers() });
    if (res.status === 401 && (headers().Authorization !== used || askToken())) res = await fetch(url, { headers: headers() });
    const urdf = await res.text();
    const robot = loader.parse(urdf);
    await new Promise((resolve) => { manager.onLoad = resolve; setTimeout(resolve, 3000); if (!manager.itemsTotal) resolve(); });
    if (this.robot) this.scene.remove(this.robot);
    robot.rotation.x = -Math.PI / 2;  // URDF is z-up, three.js y-up
    // Show visuals when the model has them, else its collision shapes.
    let visuals = 0;
    robot.traverse((o) => { if (o.isURDFVisual && o.children.length) visuals++; });
    robot.traverse((o) => { if (o.isURDFCollider) o.visible = visuals === 0; });
    if (this.body) { this.scene.remove(this.body); this.body.traverse((o) => o.geometry?.dispose()); }
    this.body = onePiece(robot, new THREE.MeshLambertMaterial({ color: 0xd8d8d8 }));
    this.scene.add(this.body);
    this.scene.add(robot);
    this.robot = robot;
    this.frame();
    this.dirty = true;
    return robot;
  }
  frame() {
    const box = new THREE.Box3().setFromObject(this.robot);
    if (box.isEmpty()) return;
    const c = box.getCenter(new THREE.Vector3()), s = box.getSize(new THREE.Vector3());
    const r = Math.max(s.x, s.y, s.z);
    this.grid.position.y = box.min.y;  // the floor under the robot
    this.controls.target.copy(c);
    // in front of the robot (URDF +x), a little to its left (URDF +y is three.js -z), as the verifier renders
    this.camera.position.set(c.x + r * 1.6, c.y + r * 0.3, c.z - r * 0.7);
    this.camera.near = r / 100; this.camera.far = r * 40; this.camera.updateProjectionMatrix();
    this.controls.update();
  }
  setJoints(names, values) {
    if (!this.robot) return;
    for (let i = 0; i < names.length; i++) {
      const j = this.robot.joints[names[i]];
      if (j && j.setJointValue(values[i])) this.dirty = true;
    }
  }
  /** Draw when something changed (a pose, the camera, the size): an idle page costs nothing. */
  render(force = false) {
    const moved = this.controls.update();
    if (!force && !moved && !this.dirty) return false;
    this.renderer.render(this.scene, this.camera);
    this.dirty = false;
    return true;
  }
}
