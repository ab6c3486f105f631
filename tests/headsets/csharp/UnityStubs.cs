// Stand-ins for the few UnityEngine and XR Hands (com.unity.xr.hands 1.4) members DexlabTeleopClient.cs uses,
// with their documented signatures, so that mcs type-checks the component outside Unity. They check syntax and
// types against these declarations only, not against the real assemblies.
using System;
using System.Collections.Generic;

namespace UnityEngine
{
    public class Object { }
    public class Component : Object { }
    public class Behaviour : Component { }
    public class MonoBehaviour : Behaviour { }
    public struct Vector3 { public float x, y, z; }
    public struct Quaternion
    {
        public float x, y, z, w;
        public static Quaternion Inverse(Quaternion q) { return q; }
        public static Quaternion operator *(Quaternion a, Quaternion b) { return a; }
    }
    public struct Pose { public Vector3 position; public Quaternion rotation; }
    public class Transform : Component
    {
        public Vector3 position;
        public Quaternion rotation;
        public Vector3 InverseTransformPoint(Vector3 p) { return p; }
    }
    public static class Mathf { public static float Max(float a, float b) { return Math.Max(a, b); } }
    public static class SystemInfo { public static string deviceUniqueIdentifier = "stub-device"; }
    public static class SubsystemManager { public static void GetSubsystems<T>(List<T> list) { list.Clear(); } }
    public sealed class HeaderAttribute : Attribute { public HeaderAttribute(string header) { } }
    public sealed class TooltipAttribute : Attribute { public TooltipAttribute(string tooltip) { } }
    public sealed class AddComponentMenu : Attribute { public AddComponentMenu(string menuName) { } }
}

namespace UnityEngine.Events
{
    public class UnityEvent<T0> { public void Invoke(T0 arg0) { } }
}

namespace UnityEngine.XR.Hands
{
    public enum XRHandJointID { Invalid = 0, Wrist = 1, Palm = 2, LittleTip = 26, EndMarker = 27 }
    public static class XRHandJointIDUtility { public static XRHandJointID FromIndex(int index) { return (XRHandJointID)(index + 1); } }
    public struct XRHandJoint
    {
        public bool TryGetPose(out Pose pose) { pose = new Pose(); return true; }
        public bool TryGetRadius(out float radius) { radius = 0.01f; return true; }
    }
    public struct XRHand
    {
        public bool isTracked { get { return true; } }
        public XRHandJoint GetJoint(XRHandJointID id) { return new XRHandJoint(); }
    }
    public class XRHandSubsystem
    {
        public bool running { get { return true; } }
        public XRHand leftHand { get { return new XRHand(); } }
        public XRHand rightHand { get { return new XRHand(); } }
    }
}
