// One teleop connection to the dexlab gateway over System.Net.WebSockets.ClientWebSocket: hello, receive loop,
// ping/round trip, hand frames that are skipped (never queued) while a send is in flight, and reconnect with
// backoff after a drop. Events fire on a thread-pool thread. No UnityEngine here.
using System;
using System.Collections.Generic;
using System.Diagnostics;
using System.IO;
using System.Net.WebSockets;
using System.Threading;
using System.Threading.Tasks;

namespace Dexlab.Teleop
{
    public enum LinkState { Connecting, Open, Reconnecting, Refused, Closed }

    public sealed class TeleopOptions
    {
        public Uri Url = new Uri("ws://127.0.0.1:8765/v1/teleop");
        /// <summary>A write-scope token (dexlab token create --scope write).</summary>
        public string Token;
        /// <summary>Calibrations are stored per device: keep it stable per headset.</summary>
        public string Device = "unity";
        public string JointSet = Messages.XrHandsJointSet;
        public string Frame = "unity";
        public double RateHz = 60;
        /// <summary>msgpack binary frames (default) or JSON text frames.</summary>
        public bool Binary = true;
        /// <summary>Send the token as an Authorization header (false: in hello.token).</summary>
        public bool TokenInHeader = true;
        public int[] BackoffMs = { 250, 500, 1000, 2000, 4000 };
        public int PingIntervalMs = 1000;
    }

    public sealed class TeleopConnection : IDisposable
    {
        static readonly HashSet<string> Refusals = new HashSet<string> { "unauthorized", "unsupported_version", "hello_required" };
        static readonly long AnchorNs = (DateTime.UtcNow - new DateTime(1970, 1, 1, 0, 0, 0, DateTimeKind.Utc)).Ticks * 100;
        static readonly Stopwatch Clock = Stopwatch.StartNew();

        readonly TeleopOptions options;
        readonly SemaphoreSlim sendLock = new SemaphoreSlim(1, 1);
        readonly CancellationTokenSource stop = new CancellationTokenSource();
        volatile ClientWebSocket socket;
        int attempt;

        public event Action<LinkState, string> StateChanged;
        public event Action<ServerMessage> MessageReceived;
        /// <summary>The link dropped (after it was open or not); the argument says why.</summary>
        public event Action<string> Dropped;

        public LinkState State { get; private set; }
        public double RttMs { get; private set; }
        public int Sessions { get; private set; }
        public long FramesSent { get; private set; }
        public long FramesSkipped { get; private set; }

        public TeleopConnection(TeleopOptions options)
        {
            this.options = options;
            State = LinkState.Closed;
            RttMs = double.NaN;
        }

        /// <summary>Wall-clock time in integer nanoseconds, monotonic within the process (t_client_ns).</summary>
        public static long NowNs()
        {
            return AnchorNs + (long)(Clock.ElapsedTicks * (1e9 / Stopwatch.Frequency));
        }

        void SetState(LinkState state, string detail)
        {
            State = state;
            var handler = StateChanged;
            if (handler != null) handler(state, detail);
        }

        /// <summary>Connect and keep reconnecting until Dispose, or until the gateway refuses this client.</summary>
        public async Task RunAsync()
        {
            var ct = stop.Token;
            while (!ct.IsCancellationRequested)
            {
                SetState(attempt == 0 ? LinkState.Connecting : LinkState.Reconnecting, options.Url.ToString());
                var ws = new ClientWebSocket();
                if (options.TokenInHeader && options.Token != null) ws.Options.SetRequestHeader("Authorization", "Bearer " + options.Token);
                string refusal = null, why = "closed";
                bool welcomed = false;
                try
                {
                    await ws.ConnectAsync(options.Url, ct).ConfigureAwait(false);
                    socket = ws;
                    var hello = Messages.Hello(options.Device, options.JointSet, options.Frame, options.RateHz,
                                               options.TokenInHeader ? null : options.Token);
                    await SendOn(ws, hello, false).ConfigureAwait(false);
                    var pinger = PingLoop(ws);
                    var buffer = new byte[64 * 1024];
                    var message = new MemoryStream();
                    while (ws.State == WebSocketState.Open)
                    {
                        var result = await ws.ReceiveAsync(new ArraySegment<byte>(buffer), ct).ConfigureAwait(false);
                        if (result.MessageType == WebSocketMessageType.Close) break;
                        message.Write(buffer, 0, result.Count);
                        if (!result.EndOfMessage) continue;
                        var msg = ServerMessage.Parse(message.ToArray(), result.MessageType == WebSocketMessageType.Binary);
                        message.SetLength(0);
                        if (msg.Type == "welcome")
                        {
                            welcomed = true;
                            attempt = 0;
                            Sessions++;
                            SetState(LinkState.Open, msg.GetString("session_id"));
                        }
                        else if (msg.Type == "pong" && msg["t_client_ns"] != null)
                        {
                            var rtt = (NowNs() - msg.GetLong("t_client_ns")) / 1e6;
                            RttMs = double.IsNaN(RttMs) ? rtt : 0.8 * RttMs + 0.2 * rtt;
                        }
                        else if (msg.Type == "error" && Refusals.Contains(msg.GetString("code")))
                        {
                            refusal = msg.GetString("code") + ": " + msg.GetString("message");
                        }
                        var handler = MessageReceived;
                        if (handler != null) handler(msg);
                    }
                    why = ws.CloseStatus.HasValue ? ((int)ws.CloseStatus.Value) + " " + ws.CloseStatusDescription : "closed";
                    GC.KeepAlive(pinger);
                }
                catch (OperationCanceledException)
                {
                    why = "aborted";
                }
                catch (WebSocketException e)
                {
                    why = Describe(e);
                }
                catch (IOException e)
                {
                    why = Describe(e);
                }
                socket = null;
                var policyClose = ws.CloseStatus.HasValue && ws.CloseStatus.Value == WebSocketCloseStatus.PolicyViolation;
                ws.Dispose();
                if (ct.IsCancellationRequested) break;
                if (refusal != null || (!welcomed && policyClose))
                {
                    SetState(LinkState.Refused, refusal ?? why);
                    return;
                }
                var dropped = Dropped;
                if (dropped != null) dropped(why);
                var delay = options.BackoffMs[Math.Min(attempt, options.BackoffMs.Length - 1)];
                attempt++;
                SetState(LinkState.Reconnecting, "connection lost (" + why + "); retrying in " + delay + " ms");
                try { await Task.Delay(delay, ct).ConfigureAwait(false); }
                catch (OperationCanceledException) { break; }
            }
            SetState(LinkState.Closed, "");
        }

        /// <summary>An exception's message with its inner ones (a TLS failure hides inside "unable to connect").</summary>
        static string Describe(Exception e)
        {
            var text = e.Message;
            for (var inner = e.InnerException; inner != null; inner = inner.InnerException) text += ": " + inner.Message;
            return text;
        }

        async Task PingLoop(ClientWebSocket ws)
        {
            while (socket == ws && ws.State == WebSocketState.Open && !stop.IsCancellationRequested)
            {
                if (State == LinkState.Open) await SendAsync(Messages.Ping(NowNs())).ConfigureAwait(false);
                try { await Task.Delay(options.PingIntervalMs, stop.Token).ConfigureAwait(false); }
                catch (OperationCanceledException) { return; }
            }
        }

        async Task<bool> SendOn(ClientWebSocket ws, Dictionary<string, object> msg, bool lockHeld)
        {
            if (!lockHeld) await sendLock.WaitAsync().ConfigureAwait(false);
            try
            {
                if (ws.State != WebSocketState.Open) return false;
                if (options.Binary)
                    await ws.SendAsync(new ArraySegment<byte>(MsgPack.Encode(msg)), WebSocketMessageType.Binary, true, stop.Token).ConfigureAwait(false);
                else
                    await ws.SendAsync(new ArraySegment<byte>(System.Text.Encoding.UTF8.GetBytes(Json.Encode(msg))),
                                       WebSocketMessageType.Text, true, stop.Token).ConfigureAwait(false);
                return true;
            }
            catch (WebSocketException) { return false; }
            catch (OperationCanceledException) { return false; }
            catch (ObjectDisposedException) { return false; }
            finally { sendLock.Release(); }
        }

        /// <summary>Send a control message (waits for a send in flight); false when not connected.</summary>
        public Task<bool> SendAsync(Dictionary<string, object> msg)
        {
            var ws = socket;
            if (ws == null || State != LinkState.Open) return Task.FromResult(false);
            return SendOn(ws, msg, false);
        }

        /// <summary>Send a hand_frame unless another send is still in flight (then it is skipped, never queued).</summary>
        public bool TrySendFrame(Dictionary<string, object> frame)
        {
            var ws = socket;
            if (ws == null || State != LinkState.Open) return false;
            if (!sendLock.Wait(0)) { FramesSkipped++; return false; }
            FramesSent++;
            _ = SendOn(ws, frame, true); // completes on its own; the lock keeps the next frame out until then
            return true;
        }

        /// <summary>Drop the socket as a network failure would (tests, or a watchdog); the link reconnects.</summary>
        public void Abort()
        {
            var ws = socket;
            if (ws != null) ws.Abort();
        }

        public void Dispose()
        {
            stop.Cancel();
            var ws = socket;
            if (ws != null) ws.Abort();
        }
    }
}
