// Wire encodings of the dexlab teleop protocol: msgpack (binary frames) and JSON (text frames).
// Values: null, bool, int/long (msgpack int), float/double (always a float, even when integral),
// string, float[]/double[] (arrays of floats), IList (arrays), IDictionary<string, object> (maps).
// Decoded maps are Dictionary<string, object>, arrays List<object>, integers long, floats double.
// No UnityEngine here: this file compiles with Mono's mcs (C# 7.2) as well as in Unity.
using System;
using System.Collections;
using System.Collections.Generic;
using System.Globalization;
using System.IO;
using System.Text;

namespace Dexlab.Teleop
{
    public static class MsgPack
    {
        public static byte[] Encode(object value)
        {
            var stream = new MemoryStream(1024);
            Write(stream, value);
            return stream.ToArray();
        }

        static void Big(Stream s, ulong v, int bytes)
        {
            for (int k = bytes - 1; k >= 0; k--) s.WriteByte((byte)(v >> (8 * k)));
        }

        static void WriteDouble(Stream s, double v)
        {
            s.WriteByte(0xcb);
            Big(s, (ulong)BitConverter.DoubleToInt64Bits(v), 8);
        }

        static void WriteInt(Stream s, long v)
        {
            if (v >= 0 && v < 0x80) s.WriteByte((byte)v);
            else if (v < 0 && v >= -32) s.WriteByte((byte)(v & 0xff));
            else if (v >= 0 && v <= uint.MaxValue) { s.WriteByte(0xce); Big(s, (ulong)v, 4); }
            else { s.WriteByte(0xd3); Big(s, (ulong)v, 8); }
        }

        static void WriteHeader(Stream s, int n, byte fix, int fixMax, byte c16, byte c32)
        {
            if (n <= fixMax) s.WriteByte((byte)(fix | n));
            else if (n <= 0xffff) { s.WriteByte(c16); Big(s, (ulong)n, 2); }
            else { s.WriteByte(c32); Big(s, (ulong)n, 4); }
        }

        static void Write(Stream s, object value)
        {
            if (value == null) { s.WriteByte(0xc0); return; }
            if (value is bool) { s.WriteByte((bool)value ? (byte)0xc3 : (byte)0xc2); return; }
            if (value is int) { WriteInt(s, (int)value); return; }
            if (value is long) { WriteInt(s, (long)value); return; }
            if (value is double) { WriteDouble(s, (double)value); return; }
            if (value is float) { WriteDouble(s, (float)value); return; }
            var text = value as string;
            if (text != null)
            {
                var bytes = Encoding.UTF8.GetBytes(text);
                if (bytes.Length < 32) s.WriteByte((byte)(0xa0 | bytes.Length));
                else if (bytes.Length <= 0xff) { s.WriteByte(0xd9); s.WriteByte((byte)bytes.Length); }
                else if (bytes.Length <= 0xffff) { s.WriteByte(0xda); Big(s, (ulong)bytes.Length, 2); }
                else { s.WriteByte(0xdb); Big(s, (ulong)bytes.Length, 4); }
                s.Write(bytes, 0, bytes.Length);
                return;
            }
            var doubles = value as double[];
            if (doubles != null)
            {
                WriteHeader(s, doubles.Length, 0x90, 15, 0xdc, 0xdd);
                foreach (var d in doubles) WriteDouble(s, d);
                return;
            }
            var floats = value as float[];
            if (floats != null)
            {
                WriteHeader(s, floats.Length, 0x90, 15, 0xdc, 0xdd);
                foreach (var f in floats) WriteDouble(s, f);
                return;
            }
            var map = value as IDictionary<string, object>;
            if (map != null)
            {
                WriteHeader(s, map.Count, 0x80, 15, 0xde, 0xdf);
                foreach (var kv in map) { Write(s, kv.Key); Write(s, kv.Value); }
                return;
            }
            var list = value as IList;
            if (list != null)
            {
                WriteHeader(s, list.Count, 0x90, 15, 0xdc, 0xdd);
                foreach (var item in list) Write(s, item);
                return;
            }
            throw new ArgumentException("msgpack: cannot encode " + value.GetType().Name);
        }

        public static object Decode(byte[] data)
        {
            int i = 0;
            var value = Read(data, ref i);
            if (i != data.Length) throw new FormatException("msgpack: trailing bytes");
            return value;
        }

        static ulong ReadBig(byte[] b, ref int i, int bytes)
        {
            if (i + bytes > b.Length) throw new FormatException("msgpack: truncated");
            ulong v = 0;
            for (int k = 0; k < bytes; k++) v = (v << 8) | b[i++];
            return v;
        }

        static string ReadString(byte[] b, ref int i, int n)
        {
            if (i + n > b.Length) throw new FormatException("msgpack: truncated");
            var s = Encoding.UTF8.GetString(b, i, n);
            i += n;
            return s;
        }

        static List<object> ReadArray(byte[] b, ref int i, int n)
        {
            var list = new List<object>(n);
            for (int k = 0; k < n; k++) list.Add(Read(b, ref i));
            return list;
        }

        static Dictionary<string, object> ReadMap(byte[] b, ref int i, int n)
        {
            var map = new Dictionary<string, object>(n);
            for (int k = 0; k < n; k++)
            {
                var key = Read(b, ref i) as string;
                if (key == null) throw new FormatException("msgpack: map key is not a string");
                map[key] = Read(b, ref i);
            }
            return map;
        }

        static object Read(byte[] b, ref int i)
        {
            if (i >= b.Length) throw new FormatException("msgpack: truncated");
            int c = b[i++];
            if (c < 0x80) return (long)c;
            if (c < 0x90) return ReadMap(b, ref i, c & 0x0f);
            if (c < 0xa0) return ReadArray(b, ref i, c & 0x0f);
            if (c < 0xc0) return ReadString(b, ref i, c & 0x1f);
            if (c >= 0xe0) return (long)(c - 0x100);
            switch (c)
            {
                case 0xc0: return null;
                case 0xc2: return false;
                case 0xc3: return true;
                case 0xc4: { int n = (int)ReadBig(b, ref i, 1); var bin = new byte[n]; Array.Copy(b, i, bin, 0, n); i += n; return bin; }
                case 0xca: return (double)BitConverter.ToSingle(BitConverter.GetBytes((int)ReadBig(b, ref i, 4)), 0);
                case 0xcb: return BitConverter.Int64BitsToDouble((long)ReadBig(b, ref i, 8));
                case 0xcc: return (long)ReadBig(b, ref i, 1);
                case 0xcd: return (long)ReadBig(b, ref i, 2);
                case 0xce: return (long)ReadBig(b, ref i, 4);
                case 0xcf: return (long)ReadBig(b, ref i, 8);
                case 0xd0: return (long)(sbyte)ReadBig(b, ref i, 1);
                case 0xd1: return (long)(short)ReadBig(b, ref i, 2);
                case 0xd2: return (long)(int)ReadBig(b, ref i, 4);
                case 0xd3: return (long)ReadBig(b, ref i, 8);
                case 0xd9: return ReadString(b, ref i, (int)ReadBig(b, ref i, 1));
                case 0xda: return ReadString(b, ref i, (int)ReadBig(b, ref i, 2));
                case 0xdb: return ReadString(b, ref i, (int)ReadBig(b, ref i, 4));
                case 0xdc: return ReadArray(b, ref i, (int)ReadBig(b, ref i, 2));
                case 0xdd: return ReadArray(b, ref i, (int)ReadBig(b, ref i, 4));
                case 0xde: return ReadMap(b, ref i, (int)ReadBig(b, ref i, 2));
                case 0xdf: return ReadMap(b, ref i, (int)ReadBig(b, ref i, 4));
                default: throw new FormatException("msgpack: unsupported type 0x" + c.ToString("x2"));
            }
        }
    }

    public static class Json
    {
        public static string Encode(object value)
        {
            var sb = new StringBuilder(1024);
            Write(sb, value);
            return sb.ToString();
        }

        static void WriteDouble(StringBuilder sb, double v)
        {
            if (double.IsNaN(v) || double.IsInfinity(v)) throw new ArgumentException("JSON has no NaN or infinity");
            var text = v.ToString("R", CultureInfo.InvariantCulture);
            sb.Append(text);
            if (text.IndexOfAny(new[] { '.', 'E', 'e' }) < 0) sb.Append(".0"); // stays a float on the wire
        }

        static void WriteString(StringBuilder sb, string s)
        {
            sb.Append('"');
            foreach (var ch in s)
            {
                if (ch == '"' || ch == '\\') sb.Append('\\').Append(ch);
                else if (ch < 0x20) sb.Append("\\u").Append(((int)ch).ToString("x4"));
                else sb.Append(ch);
            }
            sb.Append('"');
        }

        static void Write(StringBuilder sb, object value)
        {
            if (value == null) { sb.Append("null"); return; }
            if (value is bool) { sb.Append((bool)value ? "true" : "false"); return; }
            if (value is int || value is long) { sb.Append(Convert.ToInt64(value).ToString(CultureInfo.InvariantCulture)); return; }
            if (value is double) { WriteDouble(sb, (double)value); return; }
            if (value is float) { WriteDouble(sb, (float)value); return; }
            var text = value as string;
            if (text != null) { WriteString(sb, text); return; }
            var map = value as IDictionary<string, object>;
            if (map != null)
            {
                sb.Append('{');
                bool first = true;
                foreach (var kv in map)
                {
                    if (!first) sb.Append(',');
                    first = false;
                    WriteString(sb, kv.Key);
                    sb.Append(':');
                    Write(sb, kv.Value);
                }
                sb.Append('}');
                return;
            }
            var list = value as IEnumerable;
            if (list != null)
            {
                sb.Append('[');
                bool first = true;
                foreach (var item in list)
                {
                    if (!first) sb.Append(',');
                    first = false;
                    Write(sb, item);
                }
                sb.Append(']');
                return;
            }
            throw new ArgumentException("JSON: cannot encode " + value.GetType().Name);
        }

        public static object Decode(string text)
        {
            int i = 0;
            var value = Read(text, ref i);
            Skip(text, ref i);
            if (i != text.Length) throw new FormatException("JSON: trailing characters");
            return value;
        }

        static void Skip(string t, ref int i)
        {
            while (i < t.Length && char.IsWhiteSpace(t[i])) i++;
        }

        static void Expect(string t, ref int i, char c)
        {
            Skip(t, ref i);
            if (i >= t.Length || t[i] != c) throw new FormatException("JSON: expected '" + c + "' at " + i);
            i++;
        }

        static object Read(string t, ref int i)
        {
            Skip(t, ref i);
            if (i >= t.Length) throw new FormatException("JSON: truncated");
            char c = t[i];
            if (c == '{')
            {
                i++;
                var map = new Dictionary<string, object>();
                Skip(t, ref i);
                if (i < t.Length && t[i] == '}') { i++; return map; }
                while (true)
                {
                    Skip(t, ref i);
                    var key = ReadString(t, ref i);
                    Expect(t, ref i, ':');
                    map[key] = Read(t, ref i);
                    Skip(t, ref i);
                    if (i < t.Length && t[i] == ',') { i++; continue; }
                    Expect(t, ref i, '}');
                    return map;
                }
            }
            if (c == '[')
            {
                i++;
                var list = new List<object>();
                Skip(t, ref i);
                if (i < t.Length && t[i] == ']') { i++; return list; }
                while (true)
                {
                    list.Add(Read(t, ref i));
                    Skip(t, ref i);
                    if (i < t.Length && t[i] == ',') { i++; continue; }
                    Expect(t, ref i, ']');
                    return list;
                }
            }
            if (c == '"') return ReadString(t, ref i);
            if (string.CompareOrdinal(t, i, "true", 0, 4) == 0) { i += 4; return true; }
            if (string.CompareOrdinal(t, i, "false", 0, 5) == 0) { i += 5; return false; }
            if (string.CompareOrdinal(t, i, "null", 0, 4) == 0) { i += 4; return null; }
            int start = i;
            while (i < t.Length && "+-0123456789.eE".IndexOf(t[i]) >= 0) i++;
            var number = t.Substring(start, i - start);
            if (number.Length == 0) throw new FormatException("JSON: unexpected '" + c + "' at " + start);
            long whole;
            if (number.IndexOfAny(new[] { '.', 'e', 'E' }) < 0 && long.TryParse(number, NumberStyles.Integer, CultureInfo.InvariantCulture, out whole))
                return whole;
            return double.Parse(number, NumberStyles.Float, CultureInfo.InvariantCulture);
        }

        static string ReadString(string t, ref int i)
        {
            if (i >= t.Length || t[i] != '"') throw new FormatException("JSON: expected a string at " + i);
            i++;
            var sb = new StringBuilder();
            while (i < t.Length && t[i] != '"')
            {
                char ch = t[i++];
                if (ch != '\\') { sb.Append(ch); continue; }
                char e = t[i++];
                switch (e)
                {
                    case 'n': sb.Append('\n'); break;
                    case 't': sb.Append('\t'); break;
                    case 'r': sb.Append('\r'); break;
                    case 'b': sb.Append('\b'); break;
                    case 'f': sb.Append('\f'); break;
                    case 'u': sb.Append((char)Convert.ToInt32(t.Substring(i, 4), 16)); i += 4; break;
                    default: sb.Append(e); break;
                }
            }
            if (i >= t.Length) throw new FormatException("JSON: unterminated string");
            i++;
            return sb.ToString();
        }
    }
}
