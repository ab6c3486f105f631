// The Unity-facing part of the dexlab teleop client: reads both hands from XRHandSubsystem (com.unity.xr.hands,
// which MRTK3 uses on HoloLens 2) in the xrhands joint set and Unity frame, and drives the engine-free protocol
// core (Runtime/Core). Kept thin on purpose: it is the one part that cannot be compiled or run outside Unity.
using System;
using System.Collections.Concurrent;
using System.Collections.Generic;
using UnityEngine;
using UnityEngine.Events;
using UnityEngine.XR.Hands;

namespace Dexlab.Teleop
{
    [AddComponentMenu("dexlab/Dexlab Teleop Client")]
    public sealed class DexlabTeleopClient : MonoBehaviour
    {
        [Header("Gateway")]
        [Tooltip("ws://HOST:8765/v1/teleop, or wss:// when the gateway has DEXLAB_TLS_CERT / DEXLAB_TLS_KEY")]
        public string gatewayUrl = "ws://192.168.1.10:8765/v1/teleop";
        [Tooltip("A write-scope token: dexlab token create --scope write (or a dashboard Headset link's token)")]
        public string token = "";
        public string dataset = "demos";
        [Tooltip("bottle, ball or drill")]
        public string task = "bottle";
        public bool connectOnStart = true;
        [Tooltip("Nominal hand-tracking rate sent in hello (HoloLens 2 ~30, Quest 30/60, PC headsets up to 90)")]
        public float nominalRateHz = 60f;

        [Header("Operator")]
        [Tooltip("Engage the clutch while the LEFT thumb and index pinch (the right hand drives the robot)")]
        public bool leftPinchClutch = true;
        [Tooltip("Optional: the XR camera and the XR Origin's tracking space, to stream the head pose")]
        public Transform headCamera;
        public Transform trackingSpace;

        [Header("Events (main thread)")]
        public UnityEvent<string> onLinkState = new UnityEvent<string>();
        public UnityEvent<string> onNotice = new UnityEvent<string>();
        public UnityEvent<string> onRobotState = new UnityEvent<string>();
        public UnityEvent<string> onEpisodeSaved = new UnityEvent<string>();

        readonly ConcurrentQueue<Action> mainThread = new ConcurrentQueue<Action>();
        readonly List<XRHandSubsystem> subsystems = new List<XRHandSubsystem>();
        readonly HandJoint[] left = new HandJoint[Messages.XrHandsJointCount];
        readonly HandJoint[] right = new HandJoint[Messages.XrHandsJointCount];
        XRHandSubsystem hands;
        TeleopConnection link;
        TeleopSession session;
        bool leftPinched, haveLeft, haveRight;

        public TeleopSession Session { get { return session; } }

        void Start() { if (connectOnStart) Connect(); }

        /// <summary>Connect (and keep reconnecting) with the inspector settings.</summary>
        public void Connect()
        {
            Disconnect();
            var device = SystemInfo.deviceUniqueIdentifier;
            link = new TeleopConnection(new TeleopOptions {
                Url = new Uri(gatewayUrl), Token = token, Device = device.Length > 64 ? device.Substring(0, 64) : device,
                RateHz = Mathf.Max(1f, nominalRateHz) });
            session = new TeleopSession(link);
            link.StateChanged += (state, detail) => mainThread.Enqueue(() => onLinkState.Invoke(state + " " + detail));
            session.Notice += text => mainThread.Enqueue(() => onNotice.Invoke(text));
            session.Message += msg => {
                if (msg.Type == "robot_state") mainThread.Enqueue(() => onRobotState.Invoke(RobotSummary(msg)));
                else if (msg.Type == "episode_saved")
                    mainThread.Enqueue(() => onEpisodeSaved.Invoke("#" + msg.GetLong("episode_id") + " " + msg.GetString("status")
                                                                    + " " + msg.GetString("label")));
                else if (msg.Type == "error")
                    mainThread.Enqueue(() => onNotice.Invoke(msg.GetString("code") + ": " + msg.GetString("message")));
            };
            _ = link.RunAsync(); // runs until Disconnect, reconnecting after drops
        }

        public void Disconnect()
        {
            if (link != null) link.Dispose();
            link = null;
            session = null;
        }

        // Controls for UI buttons and voice commands.
        public void StartEpisode() { if (session != null) session.StartEpisode(dataset, task, "unity"); }
        public void EndEpisode() { if (session != null) _ = session.EndEpisode(null); }
        public void EndEpisodeSuccess() { if (session != null) _ = session.EndEpisode("success"); }
        public void EndEpisodeFailure() { if (session != null) _ = session.EndEpisode("failure"); }
        public void LabelSuccess() { if (session != null) session.Label("success"); }
        public void LabelFailure() { if (session != null) session.Label("failure"); }
        public void Discard() { if (session != null) session.Label("discard"); }
        public void EngageClutch() { SetClutch(true); }
        public void ReleaseClutch() { SetClutch(false); }
        public void SetClutch(bool engaged) { if (session != null) session.SetClutch(engaged); }

        /// <summary>Put the robot base where the right palm is now (held flat, fingers the way the robot faces).</summary>
        public void CalibrateAtRightPalm()
        {
            if (session == null || !haveRight) { onNotice.Invoke("No right hand in view: hold it up and try again."); return; }
            session.Calibrate(CalibrationMath.BaseAtPalm(right, true));
        }

        /// <summary>Reuse the transform last sent from this device (stored by the gateway).</summary>
        public void UseStoredCalibration() { if (session != null) session.UseStoredCalibration(); }

        void Update()
        {
            Action action;
            while (mainThread.TryDequeue(out action)) action();
            if (hands == null || !hands.running)
            {
                SubsystemManager.GetSubsystems(subsystems);
                hands = subsystems.Count > 0 ? subsystems[0] : null;
            }
            if (hands == null || session == null) return;
            haveLeft = Read(hands.leftHand, left);
            haveRight = Read(hands.rightHand, right);
            if (leftPinchClutch)
            {
                // Hysteresis: closes below 2 cm, opens above 4.5 cm.
                var gap = haveLeft ? CalibrationMath.PinchGap(left) : 1.0;
                var pinched = leftPinched ? gap < 0.045 : gap < 0.02;
                if (pinched != leftPinched) session.SetClutch(pinched);
                leftPinched = pinched;
            }
            session.SendHands(haveLeft ? left : null, haveRight ? right : null, HeadPose(), TeleopConnection.NowNs());
        }

        static bool Read(XRHand hand, HandJoint[] joints)
        {
            if (!hand.isTracked) return false;
            for (int i = 0; i < joints.Length; i++)
            {
                var joint = hand.GetJoint(XRHandJointIDUtility.FromIndex(i));
                Pose pose;
                float radius;
                if (!joint.TryGetPose(out pose)) { joints[i] = new HandJoint(TeleopPose.Identity, 0, 0); continue; }
                if (!joint.TryGetRadius(out radius)) radius = 0;
                joints[i] = new HandJoint(new TeleopPose(pose.position.x, pose.position.y, pose.position.z, pose.rotation.x,
                    pose.rotation.y, pose.rotation.z, pose.rotation.w), radius, HandJoint.AllTracked);
            }
            return joints[CalibrationMath.Wrist].Flags != 0 && joints[CalibrationMath.Palm].Flags != 0;
        }

        TeleopPose? HeadPose()
        {
            if (headCamera == null) return null;
            var p = trackingSpace != null ? trackingSpace.InverseTransformPoint(headCamera.position) : headCamera.position;
            var q = trackingSpace != null ? Quaternion.Inverse(trackingSpace.rotation) * headCamera.rotation : headCamera.rotation;
            return new TeleopPose(p.x, p.y, p.z, q.x, q.y, q.z, q.w);
        }

        static string RobotSummary(ServerMessage state)
        {
            var events = state.GetMap("events");
            var hold = state.GetString("hold");
            object success;
            var ok = events != null && events.TryGetValue("success", out success) && success is bool && (bool)success;
            return "step " + state.GetLong("step") + (hold != null ? " holding (" + hold + ")" : " engaged") + (ok ? " SUCCESS" : "")
                   + (state.GetBool("done") ? " done" : "");
        }

        void OnDestroy() { Disconnect(); }
    }
}
