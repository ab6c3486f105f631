// Episode-level client on top of TeleopConnection: calibration, episodes, clutch, labels and hand frames,
// as the public methods a UI button or a voice command calls. No UnityEngine here.
using System;
using System.Threading;
using System.Threading.Tasks;

namespace Dexlab.Teleop
{
    public sealed class TeleopSession
    {
        readonly TeleopConnection link;
        long seq;
        volatile bool clutchSent;
        int clutchWanted;
        bool calibrated;

        /// <summary>Server messages the caller may show: episode_started, episode_saved, robot_state, error, ...</summary>
        public event Action<ServerMessage> Message;
        /// <summary>Operator-facing notices (an interrupted episode, a missing calibration).</summary>
        public event Action<string> Notice;

        public volatile bool EpisodeActive;
        public ServerMessage LastRobotState, LastSaved, LastError;
        public TeleopPose? Calibration;
        public long EpisodesSaved;
        /// <summary>From `ack`: every accepted frame up to this seq is in the gateway's episode buffer.</summary>
        public long LastAckedSeq;

        public TeleopSession(TeleopConnection link)
        {
            this.link = link;
            link.MessageReceived += OnMessage;
            link.Dropped += OnDropped;
        }

        public TeleopConnection Link { get { return link; } }
        public bool ClutchEngaged { get { return Volatile.Read(ref clutchWanted) != 0; } }

        void Say(string text)
        {
            var handler = Notice;
            if (handler != null) handler(text);
        }

        void OnDropped(string why)
        {
            clutchSent = false;
            if (EpisodeActive)
            {
                EpisodeActive = false;
                Say("Connection lost during the episode (" + why + "): the gateway keeps the recorded part as an aborted " +
                    "episode, never used for training. Reconnecting; start a new episode when connected.");
            }
        }

        void OnMessage(ServerMessage msg)
        {
            switch (msg.Type)
            {
                case "welcome":
                    if (calibrated) link.SendAsync(Messages.CalibrateUseStored());
                    break;
                case "calibrated":
                    calibrated = true;
                    Calibration = msg.GetPose("transform");
                    break;
                case "episode_started":
                    clutchSent = false;
                    EpisodeActive = true;
                    break;
                case "robot_state":
                    LastRobotState = msg;
                    break;
                case "ack":
                    Interlocked.Exchange(ref LastAckedSeq, msg.GetLong("last_seq"));
                    break;
                case "episode_saved":
                    LastSaved = msg;
                    Interlocked.Increment(ref EpisodesSaved);
                    break;
                case "error":
                    LastError = msg;
                    if (msg.GetString("code") == "no_calibration")
                    {
                        calibrated = false;
                        Calibration = null;
                        Say("The gateway has no stored calibration for this device: calibrate again.");
                    }
                    break;
            }
            var handler = Message;
            if (handler != null) handler(msg);
        }

        /// <summary>Place the robot base: `worldToBase` takes the headset world (the declared frame) to the base.</summary>
        public Task<bool> Calibrate(TeleopPose worldToBase) { return link.SendAsync(Messages.Calibrate(worldToBase)); }

        public Task<bool> UseStoredCalibration() { return link.SendAsync(Messages.CalibrateUseStored()); }

        public Task<bool> StartEpisode(string dataset, string task, string notes)
        {
            return link.SendAsync(Messages.StartEpisode(dataset, task, notes));
        }

        /// <summary>End the episode, labelled when `label` is given (success, failure, discard).</summary>
        public async Task<bool> EndEpisode(string label)
        {
            if (!EpisodeActive) return false;
            if (label != null && !await link.SendAsync(Messages.Label(label, null)).ConfigureAwait(false)) return false;
            EpisodeActive = false;
            return await link.SendAsync(Messages.EndEpisode()).ConfigureAwait(false);
        }

        /// <summary>Label the running episode, or relabel the one just saved.</summary>
        public Task<bool> Label(string label) { return link.SendAsync(Messages.Label(label, null)); }

        /// <summary>The robot moves only while the clutch is engaged (sent with the next frame).</summary>
        public void SetClutch(bool engaged) { Volatile.Write(ref clutchWanted, engaged ? 1 : 0); }

        /// <summary>The right hand when tracking lost it: every joint without flags, so the robot holds at once.</summary>
        public static readonly HandJoint[] Untracked = new HandJoint[Messages.XrHandsJointCount];

        /// <summary>Stream one tracking update (during an episode); false when it was not sent. A null right hand
        /// goes out untracked (the robot holds at once, reason `tracking`), a null left hand is left out.</summary>
        public bool SendHands(HandJoint[] left, HandJoint[] right, TeleopPose? head, long tClientNs)
        {
            if (!EpisodeActive) return false;
            if (right == null) right = Untracked;
            var wanted = ClutchEngaged;
            if (wanted != clutchSent)
            {
                clutchSent = wanted;
                link.SendAsync(Messages.Clutch(wanted));
                return false;
            }
            return link.TrySendFrame(Messages.HandFrame(Interlocked.Increment(ref seq), tClientNs, left, right, head));
        }
    }
}
