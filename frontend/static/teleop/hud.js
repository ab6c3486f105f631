// In-headset display: a world-locked panel (status text + buttons pressed with the right index fingertip)
// and a marker where the robot's palm is, drawn with WebGL into the XR layer.

const VS = `attribute vec2 a; uniform mat4 mvp; uniform vec2 size; varying vec2 uv;
void main() { uv = vec2(a.x + 0.5, 0.5 - a.y); gl_Position = mvp * vec4(a * size, 0.0, 1.0); }`;
const FS = `precision mediump float; uniform sampler2D tex; uniform vec4 tint; varying vec2 uv;
void main() { gl_FragColor = texture2D(tex, uv) * tint; }`;

/** Panel size (m) and texture size (px); placed 0.5 m ahead of the viewer, 0.3 m below the eyes, tilted 0.5 rad. */
export const PANEL = { w: 0.36, h: 0.225, pxW: 640, pxH: 400, ahead: 0.5, below: 0.3, tilt: 0.5 };
const { w: PANEL_W, h: PANEL_H, pxW: PX_W, pxH: PX_H } = PANEL;
export const BUTTONS = [ // x, y, w, h in panel pixels
  { id: "episode", x: 16, y: 300, w: 190, h: 84 },
  { id: "success", x: 224, y: 300, w: 190, h: 84 },
  { id: "failure", x: 432, y: 300, w: 190, h: 84 },
];
const PRESS_M = 0.02, RELEASE_M = 0.04;

function mul(a, b) { // column-major 4x4
  const o = new Float32Array(16);
  for (let c = 0; c < 4; c++) for (let r = 0; r < 4; r++) {
    let s = 0;
    for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
    o[c * 4 + r] = s;
  }
  return o;
}

/** Column-major model matrix from position [x,y,z] and yaw (rad, about +y) then pitch (rad, about +x). */
function placement(p, yaw, pitch) {
  const cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
  // R = Ry(yaw) * Rx(pitch)
  return new Float32Array([cy, 0, -sy, 0, sy * sp, cp, cy * sp, 0, sy * cp, -sp, cy * cp, 0, p[0], p[1], p[2], 1]);
}

export class Hud {
  constructor(gl) {
    this.gl = gl;
    const prog = gl.createProgram();
    for (const [kind, src] of [[gl.VERTEX_SHADER, VS], [gl.FRAGMENT_SHADER, FS]]) {
      const s = gl.createShader(kind);
      gl.shaderSource(s, src);
      gl.compileShader(s);
      gl.attachShader(prog, s);
    }
    gl.linkProgram(prog);
    this.prog = prog;
    this.loc = { a: gl.getAttribLocation(prog, "a"), mvp: gl.getUniformLocation(prog, "mvp"),
      size: gl.getUniformLocation(prog, "size"), tint: gl.getUniformLocation(prog, "tint") };
    this.quad = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, this.quad);
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array([-0.5, -0.5, 0.5, -0.5, -0.5, 0.5, 0.5, 0.5]), gl.STATIC_DRAW);
    this.canvas = document.createElement("canvas");
    this.canvas.width = PX_W; this.canvas.height = PX_H;
    this.ctx = this.canvas.getContext("2d");
    this.panelTex = gl.createTexture();
    this.white = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, this.white);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, 1, 1, 0, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array([255, 255, 255, 255]));
    this.model = null;
    this.armed = true;
    this.marker = null;
  }

  /** Put the panel ahead of the viewer and below the eyes, tilted toward them. */
  placeInFront(viewerTransform) {
    const { position: p, orientation: q } = viewerTransform;
    // forward = -z of the viewer, projected on the floor
    const fx = -2 * (q.x * q.z + q.w * q.y), fz = -(1 - 2 * (q.x * q.x + q.y * q.y));
    const n = Math.hypot(fx, fz) || 1;
    const yaw = Math.atan2(-fx / n, -fz / n);
    this.model = placement([p.x + PANEL.ahead * fx / n, p.y - PANEL.below, p.z + PANEL.ahead * fz / n], yaw, -PANEL.tilt);
  }

  /** Redraw the panel texture: `lines` of status text, button captions and which are enabled. */
  draw(lines, captions, enabled) {
    const c = this.ctx;
    c.fillStyle = "rgba(20,24,32,0.92)"; c.fillRect(0, 0, PX_W, PX_H);
    c.fillStyle = "#e8ecf3"; c.font = "30px sans-serif";
    lines.slice(0, 7).forEach((line, k) => c.fillText(line, 20, 44 + 38 * k));
    for (const b of BUTTONS) {
      c.fillStyle = enabled[b.id] ? (b.id === "failure" ? "#b3403a" : b.id === "success" ? "#2f8f4e" : "#3560a8") : "#444b57";
      c.fillRect(b.x, b.y, b.w, b.h);
      c.fillStyle = "#fff"; c.font = "bold 30px sans-serif";
      c.fillText(captions[b.id], b.x + 14, b.y + 54);
    }
    const gl = this.gl;
    gl.bindTexture(gl.TEXTURE_2D, this.panelTex);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, gl.RGBA, gl.UNSIGNED_BYTE, this.canvas);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
  }

  /** The button id the fingertip (world [x,y,z]) just pressed, if any (edge-triggered). */
  press(tip) {
    if (!this.model || !tip) return null;
    const m = this.model, d = [tip[0] - m[12], tip[1] - m[13], tip[2] - m[14]];
    const u = d[0] * m[0] + d[1] * m[1] + d[2] * m[2];   // along panel x (m)
    const v = d[0] * m[4] + d[1] * m[5] + d[2] * m[6];   // along panel y (m)
    const w = d[0] * m[8] + d[1] * m[9] + d[2] * m[10];  // off the panel plane (m)
    if (Math.abs(w) > RELEASE_M) { this.armed = true; return null; }
    if (!this.armed || Math.abs(w) > PRESS_M) return null;
    const px = (u / PANEL_W + 0.5) * PX_W, py = (0.5 - v / PANEL_H) * PX_H;
    const hit = BUTTONS.find((b) => px >= b.x && px <= b.x + b.w && py >= b.y && py <= b.y + b.h);
    if (hit) this.armed = false;
    return hit ? hit.id : null;
  }

  render(views, layer) {
    const gl = this.gl;
    gl.useProgram(this.prog);
    gl.bindBuffer(gl.ARRAY_BUFFER, this.quad);
    gl.enableVertexAttribArray(this.loc.a);
    gl.vertexAttribPointer(this.loc.a, 2, gl.FLOAT, false, 0, 0);
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
    for (const view of views) {
      const vp = layer.getViewport(view);
      gl.viewport(vp.x, vp.y, vp.width, vp.height);
      const pv = mul(view.projectionMatrix, view.transform.inverse.matrix);
      if (this.model) this.quadAt(pv, this.model, [PANEL_W, PANEL_H], this.panelTex, [1, 1, 1, 1]);
      if (this.marker) {
        const [x, y, z] = this.marker.p;
        const m = new Float32Array([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, x, y, z, 1]);
        this.quadAt(pv, m, [0.04, 0.04], this.white, this.marker.color);
      }
    }
  }

  quadAt(pv, model, size, tex, tint) {
    const gl = this.gl;
    gl.uniformMatrix4fv(this.loc.mvp, false, mul(pv, model));
    gl.uniform2f(this.loc.size, size[0], size[1]);
    gl.uniform4fv(this.loc.tint, tint);
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.drawArrays(gl.TRIANGLE_STRIP, 0, 4);
  }
}
