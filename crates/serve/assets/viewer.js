// The ohgesture viewer: one or two BVH motions (generated, and a reference beside it), each as a
// mannequin skinned to its skeleton (the glTF that `ohgesture export` writes) and as a stick figure,
// the speech in sync, play/pause, scrub, speed and an orbiting camera. `window.ohg` exposes the
// playback state (and <body data-*> mirrors it) so tests can read the joint count and watch the time.
import * as THREE from 'three';
import { BVHLoader } from 'three/addons/BVHLoader.js';
import { OrbitControls } from 'three/addons/OrbitControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

const state = { ready: false, joints: 0, frames: 0, frame: 0, time: 0, duration: 0, playing: false, speed: 1, emotion: null, rendered: 0, mannequins: 0 };
window.ohg = state;

const $ = (id) => document.getElementById(id);
const audio = $('audio');
const stage = $('stage');
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
stage.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x1d2026);
scene.add(new THREE.HemisphereLight(0xffffff, 0x444455, 2.5));
const camera = new THREE.PerspectiveCamera(40, 1, 1, 10000);
const controls = new OrbitControls(camera, renderer.domElement);
let figures = [];
let grid = null;

// One skeleton: bones as lines, joints as spheres, posed by an AnimationMixer at any time.
class Figure {
  constructor(text, color) {
    const { skeleton, clip } = new BVHLoader().parse(text);
    this.bones = skeleton.bones;
    this.joints = this.bones.filter((b) => b.name !== 'ENDSITE');
    this.duration = clip.duration;
    this.frames = clip.tracks.length ? clip.tracks[0].times.length : 0;
    this.group = new THREE.Group();
    this.group.add(this.bones[0]);
    this.lines = new THREE.SkeletonHelper(this.bones[0]);
    this.lines.material.color = new THREE.Color(color);
    this.lines.material.vertexColors = false;
    this.mixer = new THREE.AnimationMixer(this.bones[0]);
    this.mixer.clipAction(clip).play();
    this.spheres = new THREE.InstancedMesh(new THREE.SphereGeometry(1, 12, 8),
      new THREE.MeshLambertMaterial({ color }), this.joints.length);
    this.color = color;
    this.mannequin = null;
    scene.add(this.group, this.lines, this.spheres);
  }

  /// Adds the skinned figure of `glb` (binary glTF in metres; the BVH is in `unitM` metres per unit),
  /// animated by its first clip: the mannequin in the figure's colour, or a user's character in its
  /// own materials. A file that does not load leaves the stick figure.
  async dress(glb, unitM, ownMaterials) {
    if (!glb || glb.byteLength === 0) return;
    try {
      const gltf = await new GLTFLoader().parseAsync(glb, '');
      const model = gltf.scene;
      model.scale.setScalar(1 / unitM);
      model.traverse((o) => {
        if (o.isSkinnedMesh && !ownMaterials) {
          o.material = new THREE.MeshLambertMaterial({ color: this.color });
          o.frustumCulled = false;
        }
      });
      this.mannequin = { model, mixer: new THREE.AnimationMixer(model) };
      this.mannequin.mixer.clipAction(gltf.animations[0]).play();
      this.group.add(model);
    } catch (e) {
      console.warn(`no mannequin: ${e.message}`);
    }
  }

  /// Shows the mannequin, the stick figure, or both (without a mannequin the stick figure always).
  display(skeleton) {
    const sticks = skeleton || !this.mannequin;
    this.lines.visible = sticks;
    this.spheres.visible = sticks;
  }

  /// Poses the figure at `t` seconds and returns its bounding box.
  pose(t, radius) {
    this.mixer.setTime(Math.min(t, this.duration));
    if (this.mannequin) this.mannequin.mixer.setTime(Math.min(t, this.duration));
    this.group.updateMatrixWorld(true);
    const m = new THREE.Matrix4(), p = new THREE.Vector3(), box = new THREE.Box3();
    this.joints.forEach((bone, i) => {
      bone.getWorldPosition(p);
      box.expandByPoint(p);
      this.spheres.setMatrixAt(i, m.makeScale(radius, radius, radius).setPosition(p));
    });
    this.spheres.instanceMatrix.needsUpdate = true;
    return box;
  }

  dispose() {
    scene.remove(this.group, this.lines, this.spheres);
  }
}

// Shows `texts` (generated first, then the reference) side by side, dressed in `glbs` where given,
// and frames the camera on them.
async function show(texts, glbs = [], unitM = 0.01, ownMaterials = []) {
  figures.forEach((f) => f.dispose());
  figures = texts.map((text, i) => new Figure(text, i === 0 ? 0x6fc3ff : 0xff9a6f));
  await Promise.all(figures.map((f, i) => f.dress(glbs[i], unitM, ownMaterials[i])));
  figures.forEach((f) => f.display($('skeleton').checked));
  state.mannequins = figures.filter((f) => f.mannequin).length;
  const box = figures[0].pose(0, 0);
  const centre = box.getCenter(new THREE.Vector3());
  const height = Math.max(box.getSize(new THREE.Vector3()).y, 1);
  figures.forEach((f, i) => {
    f.group.position.set((i - (figures.length - 1) / 2) * height * 0.9 - centre.x, 0, -centre.z);
    f.radius = height * 0.012;
  });
  if (grid) scene.remove(grid);
  grid = new THREE.GridHelper(height * 4, 20, 0x555a66, 0x33363d);
  grid.position.y = box.min.y;
  scene.add(grid);
  // Aimed a little below the middle, so that the feet clear the control bar.
  camera.position.set(0, centre.y + height * 0.1, height * (2.3 + 0.6 * (figures.length - 1)));
  controls.target.set(0, centre.y - height * 0.1, 0);
  controls.update();
  state.joints = figures[0].joints.length;
  state.frames = figures[0].frames;
  state.duration = Math.max(...figures.map((f) => f.duration));
  $('scrub').max = state.duration;
  $('legend').textContent = figures.length > 1 ? '· blue: generated · orange: reference' : '';
  state.ready = true;
}

function play() {
  state.playing = true;
  $('play').textContent = 'Pause';
  if (audio.src) {
    audio.currentTime = state.time;
    audio.playbackRate = state.speed;
    audio.play().catch(() => {}); // no sound allowed yet: the page's own clock runs instead
  }
}

function pause() {
  state.playing = false;
  $('play').textContent = 'Play';
  audio.pause();
}

function seek(t) {
  state.time = t;
  if (audio.src) audio.currentTime = t;
}

$('play').onclick = () => (state.playing ? pause() : play());
$('scrub').oninput = (e) => seek(Number(e.target.value));
$('speed').onchange = (e) => { state.speed = Number(e.target.value); audio.playbackRate = state.speed; };
$('skeleton').onchange = (e) => figures.forEach((f) => f.display(e.target.checked));

let last = performance.now();
function tick(now) {
  const dt = (now - last) / 1000;
  last = now;
  if (state.playing && state.ready) {
    state.time = audio.src && !audio.paused ? audio.currentTime : state.time + dt * state.speed;
    if (state.time >= state.duration) seek(0);
  }
  figures.forEach((f) => f.pose(state.time, f.radius));
  const fps = state.duration > 0 ? (state.frames - 1) / state.duration : 0;
  state.frame = Math.min(Math.round(state.time * fps), Math.max(state.frames - 1, 0));
  $('scrub').value = state.time;
  $('clock').textContent = `${state.time.toFixed(2)} / ${state.duration.toFixed(2)} s · frame ${state.frame}`;
  const { clientWidth: w, clientHeight: h } = stage;
  if (renderer.domElement.width !== w || renderer.domElement.height !== h) {
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }
  renderer.render(scene, camera);
  state.rendered += 1;
  Object.assign(document.body.dataset, {
    joints: state.joints, frame: state.frame, time: state.time.toFixed(3), playing: state.playing, rendered: state.rendered,
    mannequins: state.mannequins,
  });
  requestAnimationFrame(tick);
}

// The upload form of `ohgesture serve`: posts to /v1/generate and plays the answer with the speech.
function setupUpload(emotions, steps) {
  const form = $('upload');
  form.classList.add('on');
  if (steps) form.steps.value = steps;
  $('emotions').innerHTML = emotions.map((e) => `<option>${e.toLowerCase()}</option>`).join('');
  form.onsubmit = async (event) => {
    event.preventDefault();
    const data = new FormData(form);
    if (!form.transcript.files.length) data.delete('transcript');
    $('status').textContent = 'generating…';
    const answer = await fetch('/v1/generate', { method: 'POST', body: data });
    if (!answer.ok) {
      const body = await answer.json().catch(() => ({ error: answer.statusText }));
      $('status').textContent = `error ${answer.status}: ${body.error}`;
      return;
    }
    await show([await answer.text()]);
    audio.src = URL.createObjectURL(form.audio.files[0]);
    setEmotion(data.get('emotion'));
    $('status').textContent = `${state.frames} frames`;
    seek(0);
    play();
  };
}

function setEmotion(emotion) {
  state.emotion = emotion;
  $('emotion').textContent = emotion || '–';
}

async function start() {
  // A standalone page (`ohgesture view --html`) carries its configuration and files inline.
  const config = window.OHG_CONFIG || await (await fetch('/config.json')).json();
  setEmotion(config.emotion);
  if (config.upload) setupUpload(config.emotions || [], config.steps);
  if (config.audio) audio.src = config.audio;
  const urls = [config.motion, config.compare].filter(Boolean);
  if (urls.length) {
    const texts = await Promise.all(urls.map(async (u) => (await fetch(u)).text()));
    const glbs = await Promise.all((config.characters || []).map(async (u) => (await fetch(u)).arrayBuffer()));
    await show(texts, glbs, config.unit_m || 0.01, config.own_materials || []);
    play();
  }
  requestAnimationFrame(tick);
}

start().catch((e) => { $('status').textContent = `error: ${e.message}`; });
