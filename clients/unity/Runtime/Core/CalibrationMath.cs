// Calibration and gesture helpers on xrhands-ordered joints. No UnityEngine here.
using System;

namespace Dexlab.Teleop
{
    public static class CalibrationMath
    {
        // Indices in the xrhands joint set (XRHandJointID.ToIndex()).
        public const int Wrist = 0, Palm = 1, ThumbTip = 5, IndexTip = 10, MiddleProximal = 12;

        /// <summary>
        /// The calibrate transform (headset world -> robot base) that puts the robot base at this right palm, its
        /// x axis (forward) along the fingers projected on the floor and z up. The joints are xrhands-ordered in the
        /// Unity frame (`unityFrame`) or the OpenXR frame; the transform is for the OpenXR-convention world, which
        /// the gateway converts a Unity client's joints to before applying it.
        /// </summary>
        public static TeleopPose BaseAtPalm(HandJoint[] joints, bool unityFrame)
        {
            double sz = unityFrame ? -1.0 : 1.0; // Unity (x, y, z) is OpenXR (x, y, -z)
            var palm = joints[Palm].Pose;
            var wrist = joints[Wrist].Pose;
            var knuckle = joints[MiddleProximal].Pose;
            double ox = palm.Px, oy = palm.Py, oz = sz * palm.Pz;
            double fx = knuckle.Px - wrist.Px, fz = sz * (knuckle.Pz - wrist.Pz);
            double n = Math.Sqrt(fx * fx + fz * fz);
            if (n < 1e-6) throw new ArgumentException("hold the hand flat, fingers pointing where the robot faces");
            fx /= n;
            fz /= n;
            // Base axes in the world: X = (fx, 0, fz), Y = Z x X = (fz, 0, -fx), Z = (0, 1, 0); R has them as rows.
            var r = new[,] { { fx, 0, fz }, { fz, 0, -fx }, { 0, 1, 0 } };
            double tx = -(r[0, 0] * ox + r[0, 1] * oy + r[0, 2] * oz);
            double ty = -(r[1, 0] * ox + r[1, 1] * oy + r[1, 2] * oz);
            double tz = -(r[2, 0] * ox + r[2, 1] * oy + r[2, 2] * oz);
            double qx, qy, qz, qw;
            MatrixToQuaternion(r, out qx, out qy, out qz, out qw);
            return new TeleopPose(tx, ty, tz, qx, qy, qz, qw);
        }

        /// <summary>Thumb tip to index tip distance (m): below ~2 cm is a pinch.</summary>
        public static double PinchGap(HandJoint[] joints)
        {
            var a = joints[ThumbTip].Pose;
            var b = joints[IndexTip].Pose;
            double dx = a.Px - b.Px, dy = a.Py - b.Py, dz = a.Pz - b.Pz;
            return Math.Sqrt(dx * dx + dy * dy + dz * dz);
        }

        public static void MatrixToQuaternion(double[,] m, out double x, out double y, out double z, out double w)
        {
            double tr = m[0, 0] + m[1, 1] + m[2, 2];
            if (tr > 0)
            {
                double s = 2 * Math.Sqrt(tr + 1);
                w = s / 4; x = (m[2, 1] - m[1, 2]) / s; y = (m[0, 2] - m[2, 0]) / s; z = (m[1, 0] - m[0, 1]) / s;
            }
            else if (m[0, 0] > m[1, 1] && m[0, 0] > m[2, 2])
            {
                double s = 2 * Math.Sqrt(1 + m[0, 0] - m[1, 1] - m[2, 2]);
                w = (m[2, 1] - m[1, 2]) / s; x = s / 4; y = (m[0, 1] + m[1, 0]) / s; z = (m[0, 2] + m[2, 0]) / s;
            }
            else if (m[1, 1] > m[2, 2])
            {
                double s = 2 * Math.Sqrt(1 + m[1, 1] - m[0, 0] - m[2, 2]);
                w = (m[0, 2] - m[2, 0]) / s; x = (m[0, 1] + m[1, 0]) / s; y = s / 4; z = (m[1, 2] + m[2, 1]) / s;
            }
            else
            {
                double s = 2 * Math.Sqrt(1 + m[2, 2] - m[0, 0] - m[1, 1]);
                w = (m[1, 0] - m[0, 1]) / s; x = (m[0, 2] + m[2, 0]) / s; y = (m[1, 2] + m[2, 1]) / s; z = s / 4;
            }
            double n = Math.Sqrt(x * x + y * y + z * z + w * w);
            x /= n; y /= n; z /= n; w /= n;
        }
    }
}
