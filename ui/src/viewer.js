// The 3D view (three.js): a glTF from the API (model.glb or animation.glb), parts coloured by
// kind in the file, click-to-pick, highlights, and the disassembly animation at a given time.
import * as THREE from "three";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";

const SELECTED = new THREE.Color(0x1d6fe0);
const NOT_PLANNED = new THREE.Color(0xc0202a);

export class Viewer {
  constructor(container, { onPick } = {}) {
    this.container = container;
    this.onPick = onPick || (() => {});
    this.parts = new Map(); // part name -> mesh
    this.notPlanned = new Set();
    this.selected = null;
    this.mixer = null;
    this.duration = 0;
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    const canvas = this.renderer.domElement;
    canvas.tabIndex = 0;
    canvas.setAttribute("role", "img");
    canvas.setAttribute("aria-label", "3D view: drag to orbit, scroll to zoom, click a part for its details");
    container.append(canvas);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xeef1f5);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8899aa, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 2.0);
    sun.position.set(1, 2, 1.5);
    this.scene.add(sun);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.001, 100);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.addEventListener("change", () => this.render());
    this.raycaster = new THREE.Raycaster();
    let down = null;
    canvas.addEventListener("pointerdown", (e) => (down = [e.clientX, e.clientY]));
    canvas.addEventListener("pointerup", (e) => {
      if (down && Math.hypot(e.clientX - down[0], e.clientY - down[1]) < 4) this.pick(e);
      down = null;
    });
    this.resizer = new ResizeObserver(() => this.resize());
    this.resizer.observe(container);
    this.resize();
  }

  dispose() {
    this.resizer.disconnect();
    this.controls.dispose();
    this.renderer.dispose();
    this.renderer.domElement.remove();
  }

  resize() {
    const w = Math.max(this.container.clientWidth, 50);
    const h = Math.max(this.container.clientHeight, 50);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  render() {
    this.renderer.render(this.scene, this.camera);
  }

  async load(buffer) {
    const gltf = await new GLTFLoader().parseAsync(buffer, "");
    if (this.root) this.scene.remove(this.root);
    this.root = gltf.scene;
    this.parts.clear();
    const tcps = [];
    this.root.traverse((obj) => {
      if (obj.isMesh && obj.userData && obj.userData.part !== undefined) {
        obj.material = obj.material.clone(); // highlights are per part
        this.parts.set(obj.userData.name, obj);
      } else if (obj.isMesh && obj.userData && obj.userData.tcp) {
        tcps.push(obj);
      }
    });
    this.scene.add(this.root);
    this.mixer = null;
    this.duration = 0;
    const clip = gltf.animations[0];
    if (clip) {
      this.mixer = new THREE.AnimationMixer(this.root);
      const action = this.mixer.clipAction(clip);
      action.setLoop(THREE.LoopOnce, 1);
      action.clampWhenFinished = true; // at the makespan: the end state, not the start again
      action.play();
      this.duration = clip.duration;
      this.drawToolPaths(clip, tcps);
    }
    this.frame();
    this.setTime(0);
    return { parts: this.parts.size, duration: this.duration };
  }

  drawToolPaths(clip, tcps) {
    // The TCP markers' keyframes are the tool paths (cell frame): drawn as lines beside them.
    for (const marker of tcps) {
      const track = clip.tracks.find((t) => t.name === `${marker.name}.position`);
      if (!track || track.values.length < 6) continue;
      const geom = new THREE.BufferGeometry();
      geom.setAttribute("position", new THREE.Float32BufferAttribute(track.values, 3));
      const line = new THREE.Line(geom, new THREE.LineBasicMaterial({ color: 0xc2185b }));
      line.name = `path of ${marker.userData.tcp}`;
      marker.parent.add(line);
    }
  }

  frame(whole = false) {
    // the product (default) or everything in the file: the cell's arms and tool paths too
    const box = new THREE.Box3();
    if (!whole) for (const mesh of this.parts.values()) box.expandByObject(mesh);
    if (box.isEmpty()) box.setFromObject(this.root);
    const size = box.getSize(new THREE.Vector3()).length() || 1;
    const centre = box.getCenter(new THREE.Vector3());
    this.controls.target.copy(centre);
    this.camera.near = size / 200;
    this.camera.far = size * 50;
    // the whole cell's box is mostly empty air around the arms: come closer than for the product
    const distance = size * (whole ? 0.6 : 1);
    this.camera.position.copy(centre).add(new THREE.Vector3(0.9, 0.7, 1.1).multiplyScalar(distance));
    this.camera.updateProjectionMatrix();
    this.controls.update();
    this.render();
  }

  setTime(t) {
    // the clip's key times are float32: at the schedule's end show the clip's last frame
    const end = t >= this.duration - 1e-4 ? this.duration : t;
    if (this.mixer) this.mixer.setTime(Math.min(Math.max(end, 0), this.duration));
    this.render();
  }

  paint(name) {
    const mesh = this.parts.get(name);
    if (!mesh) return;
    const colour = name === this.selected ? SELECTED : this.notPlanned.has(name) ? NOT_PLANNED : null;
    mesh.material.emissive = colour ? colour.clone() : new THREE.Color(0x000000);
    mesh.material.emissiveIntensity = colour ? 0.8 : 0;
  }

  markNotPlanned(names) {
    const old = this.notPlanned;
    this.notPlanned = new Set(names);
    for (const n of new Set([...old, ...this.notPlanned])) this.paint(n);
    this.container.dataset.notPlanned = String(this.notPlanned.size);
    this.render();
  }

  select(name) {
    const previous = this.selected;
    this.selected = this.parts.has(name) ? name : null;
    if (previous) this.paint(previous);
    if (this.selected) this.paint(this.selected);
    this.container.dataset.selectedPart = this.selected || "";
    this.render();
    return this.selected !== null;
  }

  pick(event) {
    const rect = this.renderer.domElement.getBoundingClientRect();
    const ndc = new THREE.Vector2(
      ((event.clientX - rect.left) / rect.width) * 2 - 1,
      -((event.clientY - rect.top) / rect.height) * 2 + 1,
    );
    this.raycaster.setFromCamera(ndc, this.camera);
    const visible = [...this.parts.values()].filter((m) => {
      const s = m.getWorldScale(new THREE.Vector3());
      return s.x > 1e-6;
    });
    const hit = this.raycaster.intersectObjects(visible, false)[0];
    if (hit) this.onPick(hit.object.userData);
  }
}
