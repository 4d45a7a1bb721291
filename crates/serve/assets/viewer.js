// The ohgesture viewer: one or two BVH motions (generated, and a reference beside it), the speech in
// sync, play/pause, scrub, speed and an orbiting camera. `window.ohg` exposes the playback state (and
// <body data-*> mirrors it) so tests can read the joint count and watch the time advance.
import * as THREE from 'three';
import { BVHLoader } from 'three/addons/BVHLoader.js';
import { OrbitControls } from 'three/addons/OrbitControls.js';

const state = { ready: false, joints: 0, frames: 0, frame: 0, time: 0, duration: 0, playing: false, speed: 1, emotion: null, rendered: 0 };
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
    scene.add(this.group, this.lines, this.spheres);
  }

  /// Poses the figure at `t` seconds and returns its bounding box.
  pose(t, radius) {
    this.mixer.setTime(Math.min(t, this.duration));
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

// Shows `texts` (generated first, then the reference) side by side and frames the camera on them.
function show(texts) {
  figures.forEach((f) => f.dispose());
  figures = texts.map((text, i) => new Figure(text, i === 0 ? 0x6fc3ff : 0xff9a6f));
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
  camera.position.set(0, centre.y + height * 0.2, height * (1.9 + 0.6 * (figures.length - 1)));
  controls.target.set(0, centre.y, 0);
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
  });
  requestAnimationFrame(tick);
}

// The upload form of `ohgesture serve`: posts to /v1/generate and plays the answer with the speech.
function setupUpload(emotions) {
  const form = $('upload');
  form.classList.add('on');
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
    show([await answer.text()]);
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
  if (config.upload) setupUpload(config.emotions || []);
  if (config.audio) audio.src = config.audio;
  const urls = [config.motion, config.compare].filter(Boolean);
  if (urls.length) {
    show(await Promise.all(urls.map(async (u) => (await fetch(u)).text())));
    play();
  }
  requestAnimationFrame(tick);
}

start().catch((e) => { $('status').textContent = `error: ${e.message}`; });
