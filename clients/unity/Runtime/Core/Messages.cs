// The teleop protocol's client messages (docs/protocol.md §1.2) as maps for the wire, and read access to
// server messages. No UnityEngine here.
using System;
using System.Collections.Generic;

namespace Dexlab.Teleop
{
    /// <summary>A rigid transform: position (m) and unit quaternion (x, y, z, w).</summary>
    public struct TeleopPose
    {
        public double Px, Py, Pz, Qx, Qy, Qz, Qw;

        public TeleopPose(double px, double py, double pz, double qx, double qy, double qz, double qw)
        {
            Px = px; Py = py; Pz = pz; Qx = qx; Qy = qy; Qz = qz; Qw = qw;
        }

        public static readonly TeleopPose Identity = new TeleopPose(0, 0, 0, 0, 0, 0, 1);

        public Dictionary<string, object> ToWire()
        {
            return new Dictionary<string, object> {
                { "p", new[] { Px, Py, Pz } }, { "q", new[] { Qx, Qy, Qz, Qw } } };
        }
    }

    /// <summary>One hand joint in the declared frame: pose, radius (m) and XrSpaceLocationFlags.</summary>
    public struct HandJoint
    {
        public const int AllTracked = 15;   // ORIENTATION_VALID | POSITION_VALID | ORIENTATION_TRACKED | POSITION_TRACKED
        public const int ValidNotTracked = 3;

        public TeleopPose Pose;
        public double Radius;
        public int Flags;

        public HandJoint(TeleopPose pose, double radius, int flags)
        {
            Pose = pose; Radius = radius; Flags = flags;
        }

        public Dictionary<string, object> ToWire()
        {
            return new Dictionary<string, object> {
                { "p", new[] { Pose.Px, Pose.Py, Pose.Pz } }, { "q", new[] { Pose.Qx, Pose.Qy, Pose.Qz, Pose.Qw } },
                { "r", Radius }, { "flags", Flags } };
        }
    }

    /// <summary>Builders of every client message.</summary>
    public static class Messages
    {
        public const string Protocol = "1.0";
        /// <summary>Unity XR Hands array order (XRHandJointID.ToIndex()): Wrist, Palm, ThumbMetacarpal ... LittleTip.</summary>
        public const string XrHandsJointSet = "xrhands";
        public const int XrHandsJointCount = 26;

        static Dictionary<string, object> Msg(string type)
        {
            return new Dictionary<string, object> { { "type", type } };
        }

        public static Dictionary<string, object> Hello(string device, string jointSet, string frame, double rateHz, string token)
        {
            var m = Msg("hello");
            m["protocol"] = Protocol;
            m["device"] = device;
            m["joint_set"] = jointSet;
            m["frame"] = frame;
            m["rate_hz"] = rateHz;
            if (token != null) m["token"] = token;
            return m;
        }

        public static Dictionary<string, object> Calibrate(TeleopPose worldToBase)
        {
            var m = Msg("calibrate");
            m["transform"] = worldToBase.ToWire();
            return m;
        }

        public static Dictionary<string, object> CalibrateUseStored()
        {
            var m = Msg("calibrate");
            m["use_stored"] = true;
            return m;
        }

        public static Dictionary<string, object> StartEpisode(string dataset, string task, string notes)
        {
            var m = Msg("start_episode");
            m["dataset"] = dataset;
            m["task"] = task;
            if (!string.IsNullOrEmpty(notes)) m["notes"] = notes;
            return m;
        }

        /// <summary>A hand_frame; a null (or empty) hand is left out: the robot holds while the right one is missing.</summary>
        public static Dictionary<string, object> HandFrame(long seq, long tClientNs, HandJoint[] left, HandJoint[] right,
                                                          TeleopPose? head)
        {
            var hands = new Dictionary<string, object>();
            if (left != null && left.Length > 0) hands["left"] = Hand(left);
            if (right != null && right.Length > 0) hands["right"] = Hand(right);
            var m = Msg("hand_frame");
            m["seq"] = seq;
            m["t_client_ns"] = tClientNs;
            m["hands"] = hands;
            if (head.HasValue) m["head"] = head.Value.ToWire();
            return m;
        }

        static Dictionary<string, object> Hand(HandJoint[] joints)
        {
            var list = new List<object>(joints.Length);
            foreach (var j in joints) list.Add(j.ToWire());
            return new Dictionary<string, object> { { "joints", list } };
        }

        public static Dictionary<string, object> Clutch(bool engaged)
        {
            var m = Msg("clutch");
            m["engaged"] = engaged;
            return m;
        }

        public static Dictionary<string, object> Label(string label, string notes)
        {
            var m = Msg("label");
            m["label"] = label;
            if (!string.IsNullOrEmpty(notes)) m["notes"] = notes;
            return m;
        }

        public static Dictionary<string, object> EndEpisode() { return Msg("end_episode"); }

        public static Dictionary<string, object> Ping(long tClientNs)
        {
            var m = Msg("ping");
            m["t_client_ns"] = tClientNs;
            return m;
        }
    }

    /// <summary>A decoded server message; unknown types and fields are kept and may be ignored.</summary>
    public sealed class ServerMessage
    {
        public readonly Dictionary<string, object> Fields;

        public ServerMessage(Dictionary<string, object> fields) { Fields = fields; }

        public string Type { get { return GetString("type"); } }

        public object this[string key] { get { object v; return Fields.TryGetValue(key, out v) ? v : null; } }

        public string GetString(string key) { return this[key] as string; }

        public long GetLong(string key)
        {
            var v = this[key];
            return v == null ? 0 : Convert.ToInt64(v);
        }

        public double GetDouble(string key)
        {
            var v = this[key];
            return v == null ? 0.0 : Convert.ToDouble(v);
        }

        public bool GetBool(string key)
        {
            var v = this[key];
            return v is bool && (bool)v;
        }

        public Dictionary<string, object> GetMap(string key) { return this[key] as Dictionary<string, object>; }

        /// <summary>A pose field ({p, q}) of this message, e.g. robot_state.ee or calibrated.transform.</summary>
        public TeleopPose GetPose(string key)
        {
            var map = GetMap(key);
            var p = (List<object>)map["p"];
            var q = (List<object>)map["q"];
            return new TeleopPose(Convert.ToDouble(p[0]), Convert.ToDouble(p[1]), Convert.ToDouble(p[2]),
                                  Convert.ToDouble(q[0]), Convert.ToDouble(q[1]), Convert.ToDouble(q[2]), Convert.ToDouble(q[3]));
        }

        public static ServerMessage Parse(byte[] data, bool binary)
        {
            var value = binary ? MsgPack.Decode(data) : Json.Decode(System.Text.Encoding.UTF8.GetString(data));
            var map = value as Dictionary<string, object>;
            if (map == null) throw new FormatException("server message is not an object");
            return new ServerMessage(map);
        }
    }
}
