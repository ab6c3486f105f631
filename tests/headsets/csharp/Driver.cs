// Console driver for the Unity package's protocol core (clients/unity/Runtime/Core), compiled with Mono's mcs
// by tests/headsets/test_unity_core.py: streams a scripted right-hand path (a JSON file the test writes, in the
// xrhands joint set and Unity frame) through a real gateway and prints one JSON summary line.
using System;
using System.Collections.Generic;
using System.IO;
using System.Threading;
using Dexlab.Teleop;

public static class Driver
{
    static Dictionary<string, string> Args(string[] argv)
    {
        var args = new Dictionary<string, string>();
        for (int k = 0; k + 1 < argv.Length; k += 2) args[argv[k].TrimStart('-')] = argv[k + 1];
        return args;
    }

    static bool WaitFor(Func<bool> condition, double seconds)
    {
        var deadline = DateTime.UtcNow.AddSeconds(seconds);
        while (DateTime.UtcNow < deadline)
        {
            if (condition()) return true;
            Thread.Sleep(5);
        }
        return condition();
    }

    static HandJoint[] Joints(List<object> rows)
    {
        var joints = new HandJoint[rows.Count];
        for (int k = 0; k < rows.Count; k++)
        {
            var r = (List<object>)rows[k];
            Func<int, double> v = i => Convert.ToDouble(r[i]);
            joints[k] = new HandJoint(new TeleopPose(v(0), v(1), v(2), v(3), v(4), v(5), v(6)), v(7), HandJoint.AllTracked);
        }
        return joints;
    }

    static string lastDrop = "";

    static int Fail(string what, TeleopConnection link)
    {
        Console.WriteLine(Json.Encode(new Dictionary<string, object> {
            { "error", what }, { "state", link.State.ToString() }, { "last_drop", lastDrop } }));
        link.Dispose();
        return 2;
    }

    public static int Main(string[] argv)
    {
        var args = Args(argv);
        var script = (Dictionary<string, object>)Json.Decode(File.ReadAllText(args["path"]));
        var frames = (List<object>)script["frames"];
        var rate = Convert.ToDouble(script["rate_hz"]);
        if (args.ContainsKey("print-calibration")) // the robot base at the first frame's right palm
        {
            Console.WriteLine(Json.Encode(CalibrationMath.BaseAtPalm(Joints((List<object>)frames[0]), true).ToWire()));
            return 0;
        }
        int dropAfter = args.ContainsKey("drop-after") ? int.Parse(args["drop-after"]) : -1;
        // --lose-right A:B: the right hand is out of view (null) for frames A..B-1
        var lose = args.ContainsKey("lose-right") ? args["lose-right"].Split(':') : new[] { "-1", "-1" };
        int loseFrom = int.Parse(lose[0]), loseTo = int.Parse(lose[1]);
        var options = new TeleopOptions {
            Url = new Uri(args["url"]), Token = args["token"], Device = "mono-driver", RateHz = rate,
            Binary = !args.ContainsKey("encoding") || args["encoding"] == "msgpack" };
        var link = new TeleopConnection(options);
        var session = new TeleopSession(link);
        var refusal = "";
        long robotStates = 0, acks = 0;
        var notices = new List<object>();
        link.StateChanged += (state, detail) => { if (state == LinkState.Refused) refusal = detail; };
        link.Dropped += why => lastDrop = why;
        session.Message += m => {
            if (m.Type == "robot_state") Interlocked.Increment(ref robotStates);
            else if (m.Type == "ack") Interlocked.Increment(ref acks);
        };
        session.Notice += text => { lock (notices) notices.Add(text); };
        var run = link.RunAsync();

        if (!WaitFor(() => link.State == LinkState.Open || link.State == LinkState.Refused, 20)) return Fail("no welcome", link);
        if (link.State == LinkState.Refused)
        {
            Console.WriteLine(Json.Encode(new Dictionary<string, object> { { "refused", refusal } }));
            return 3;
        }
        var cal = (Dictionary<string, object>)script["calibration"];
        var p = (List<object>)cal["p"];
        var q = (List<object>)cal["q"];
        session.Calibrate(new TeleopPose(Convert.ToDouble(p[0]), Convert.ToDouble(p[1]), Convert.ToDouble(p[2]),
            Convert.ToDouble(q[0]), Convert.ToDouble(q[1]), Convert.ToDouble(q[2]), Convert.ToDouble(q[3]))).Wait();
        if (!WaitFor(() => session.Calibration.HasValue, 10)) return Fail("no calibrated", link);

        var dataset = args["dataset"];
        var task = args.ContainsKey("task") ? args["task"] : "bottle";
        var sent = 0;
        var started = DateTime.UtcNow;
        var interrupted = false;
        for (int attempt = 0; attempt < 2; attempt++)
        {
            session.StartEpisode(dataset, task, "mono driver").Wait();
            if (!WaitFor(() => session.EpisodeActive, 20)) return Fail("no episode_started", link);
            session.SetClutch(true);
            var period = 1.0 / rate;
            var t0 = DateTime.UtcNow;
            bool dropped = false;
            for (int k = 0; k < frames.Count; k++)
            {
                var right = k >= loseFrom && k < loseTo ? null : Joints((List<object>)frames[k]);
                if (session.SendHands(null, right, null, TeleopConnection.NowNs())) sent++;
                if (k == dropAfter && attempt == 0)
                {
                    link.Abort();
                    dropped = true;
                    break;
                }
                var wait = t0.AddSeconds((k + 1) * period) - DateTime.UtcNow;
                if (wait > TimeSpan.Zero) Thread.Sleep(wait);
            }
            if (!dropped) break;
            interrupted = true;
            if (!WaitFor(() => link.Sessions >= 2 && link.State == LinkState.Open, 20)) return Fail("no reconnect", link);
            if (!WaitFor(() => session.Calibration.HasValue, 5)) return Fail("no calibration after reconnect", link);
        }
        var seconds = (DateTime.UtcNow - started).TotalSeconds;
        session.SetClutch(false);
        var saved = Interlocked.Read(ref session.EpisodesSaved);
        session.EndEpisode("success").Wait();
        if (!WaitFor(() => Interlocked.Read(ref session.EpisodesSaved) > saved, 30)) return Fail("no episode_saved", link);
        var last = session.LastSaved;
        var summary = new Dictionary<string, object> {
            { "episode_id", last.GetLong("episode_id") }, { "steps", last.GetLong("steps") },
            { "hand_frames", last.GetLong("hand_frames") }, { "status", last.GetString("status") },
            { "label", last.GetString("label") }, { "rtt_ms", link.RttMs }, { "frames_sent", link.FramesSent },
            { "frames_skipped", link.FramesSkipped }, { "robot_states", Interlocked.Read(ref robotStates) },
            { "acks", Interlocked.Read(ref acks) }, { "last_acked_seq", Interlocked.Read(ref session.LastAckedSeq) },
            { "sessions", link.Sessions }, { "interrupted", interrupted },
            { "stream_hz", sent / Math.Max(seconds, 1e-3) }, { "notices", notices } };
        link.Dispose();
        run.Wait(5000);
        Console.WriteLine(Json.Encode(summary));
        return 0;
    }
}
