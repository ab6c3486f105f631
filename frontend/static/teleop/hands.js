// WebXR hands -> protocol joints (`webxr25`, OpenXR frame), pinch detection and the calibration transform.
import { asFloat } from "./msgpack.js";

/** WebXR `XRHandJoint` order: the protocol's `webxr25` joint set. */
export const WEBXR25 = [
  "wrist",
  "thumb-metacarpal", "thumb-phalanx-proximal", "thumb-phalanx-distal", "thumb-tip",
  ...["index-finger", "middle-finger", "ring-finger", "pinky-finger"].flatMap((f) =>
    ["metacarpal", "phalanx-proximal", "phalanx-intermediate", "phalanx-distal", "tip"].map((p) => `${f}-${p}`)),
];
const THUMB_TIP = 4, INDEX_TIP = 9, MIDDLE_METACARPAL = 10, MIDDLE_PROXIMAL = 11;

// XrSpaceLocationFlags: ORIENTATION_VALID | POSITION_VALID | ORIENTATION_TRACKED | POSITION_TRACKED.
const TRACKED = 15, VALID_NOT_TRACKED = 3;

/**
 * The 25 joints of `hand` at `frame` in `space`: [{p, q, r, flags}] (floats marked for msgpack), or null when
 * the runtime has no pose for the wrist (the hand is then left out of the frame: tracking lost).
 */
export function readHand(frame, hand, space) {
  const joints = new Array(WEBXR25.length);
  let posed = 0;
  for (let k = 0; k < WEBXR25.length; k++) {
    const pose = frame.getJointPose(hand.get(WEBXR25[k]), space);
    if (!pose) { joints[k] = UNTRACKED[k]; continue; }
    const { position: t, orientation: o } = pose.transform;
    joints[k] = { p: new Float64Array([t.x, t.y, t.z]), q: new Float64Array([o.x, o.y, o.z, o.w]),
      r: asFloat(pose.radius ?? 0), flags: pose.emulatedPosition ? VALID_NOT_TRACKED : TRACKED };
    posed++;
  }
  return joints[0].flags ? { joints, posed } : null;
}

/** The right hand when the runtime lost it: every joint without flags, so the robot holds at once ("tracking"). */
export const UNTRACKED = Object.freeze(Array.from({ length: WEBXR25.length }, () =>
  ({ p: new Float64Array(3), q: new Float64Array([0, 0, 0, 1]), r: asFloat(0), flags: 0 })));

const dist = (a, b) => Math.hypot(a.p[0] - b.p[0], a.p[1] - b.p[1], a.p[2] - b.p[2]);

/** Thumb tip to index tip (m). */
export const pinchGap = (joints) => dist(joints[THUMB_TIP], joints[INDEX_TIP]);

/** Pinch with hysteresis: closes below `on` metres, opens above `off`. */
export class PinchDetector {
  constructor(on = 0.02, off = 0.045) { this.on = on; this.off = off; this.closed = false; }
  update(joints) {
    if (!joints) { this.closed = false; return false; }
    const gap = pinchGap(joints);
    this.closed = this.closed ? gap < this.off : gap < this.on;
    return this.closed;
  }
}

/** Palm centre as the gateway synthesises it: between the middle metacarpal and middle proximal joints. */
export function palmCentre(joints) {
  const a = joints[MIDDLE_METACARPAL].p, b = joints[MIDDLE_PROXIMAL].p;
  return [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2];
}

/**
 * The `calibrate.transform` (headset world -> robot base) that puts the robot base at the right palm, its x axis
 * (forward) along the fingers projected on the floor, z up. World is OpenXR: right-handed, +y up.
 */
export function calibrationFromPalm(joints) {
  const origin = palmCentre(joints);
  const wrist = joints[0].p, knuckle = joints[MIDDLE_PROXIMAL].p;
  let fx = knuckle[0] - wrist[0], fz = knuckle[2] - wrist[2];
  const n = Math.hypot(fx, fz);
  if (n < 1e-6) throw new Error("hold the hand flat, fingers pointing where the robot faces");
  fx /= n; fz /= n;
  // Base axes in world coordinates: X = forward (fx, 0, fz), Z = up (0, 1, 0), Y = Z x X = (fz, 0, -fx).
  // World -> base rotation R has these as rows; t = -R * origin.
  const R = [[fx, 0, fz], [fz, 0, -fx], [0, 1, 0]];
  const t = R.map((row) => -(row[0] * origin[0] + row[1] * origin[1] + row[2] * origin[2]));
  return { p: new Float64Array(t), q: new Float64Array(matrixToQuat(R)) };
}

/** Unit quaternion (x, y, z, w) of a 3x3 rotation matrix given as rows. */
export function matrixToQuat(m) {
  const tr = m[0][0] + m[1][1] + m[2][2];
  let x, y, z, w;
  if (tr > 0) {
    const s = 2 * Math.sqrt(tr + 1);
    w = s / 4; x = (m[2][1] - m[1][2]) / s; y = (m[0][2] - m[2][0]) / s; z = (m[1][0] - m[0][1]) / s;
  } else if (m[0][0] > m[1][1] && m[0][0] > m[2][2]) {
    const s = 2 * Math.sqrt(1 + m[0][0] - m[1][1] - m[2][2]);
    w = (m[2][1] - m[1][2]) / s; x = s / 4; y = (m[0][1] + m[1][0]) / s; z = (m[0][2] + m[2][0]) / s;
  } else if (m[1][1] > m[2][2]) {
    const s = 2 * Math.sqrt(1 + m[1][1] - m[0][0] - m[2][2]);
    w = (m[0][2] - m[2][0]) / s; x = (m[0][1] + m[1][0]) / s; y = s / 4; z = (m[1][2] + m[2][1]) / s;
  } else {
    const s = 2 * Math.sqrt(1 + m[2][2] - m[0][0] - m[1][1]);
    w = (m[1][0] - m[0][1]) / s; x = (m[0][2] + m[2][0]) / s; y = (m[1][2] + m[2][1]) / s; z = s / 4;
  }
  const n = Math.hypot(x, y, z, w);
  return [x / n, y / n, z / n, w / n];
}

/** A robot-base point back in the headset world, through the inverse of `calibration` ({p: t, q: q_R}). */
export function baseToWorld(calibration, point) {
  const [x, y, z, w] = calibration.q, t = calibration.p;
  const d = [0, 1, 2].map((k) => point[k] - t[k]);
  // world = R^T (p_base - t), R the rotation of q
  const R = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]];
  return [0, 1, 2].map((c) => R[0][c] * d[0] + R[1][c] * d[1] + R[2][c] * d[2]);
}
