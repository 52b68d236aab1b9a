#version 450
// Used by both passes (left: with limits.frag; right: depth only).
// Projects world-frame vertices with the pinhole model of facet/sensor/camera.hpp: pixel (i, j) has
// its centre at u = i, v = j, i.e. at framebuffer coordinates (i + 0.5, j + 0.5).
layout(location = 0) in vec3 in_position;
layout(location = 1) in uint in_face;

layout(push_constant) uniform Push {
  mat4 T_cam_world;
  vec4 intrinsics;  // fx, fy, cx, cy
  vec4 viewport;    // width, height, near_m, far_m
  vec4 range;       // used by limits.frag
  vec4 stereo;      // used by limits.frag; z: faces per view (normals of view k start at k * z)
} pc;

// Per face index, in the camera frame; for a batch of views (Projector::projectMany) view k's block
// of stereo.z (the face count) normals starts at k * stereo.z, and view k is drawn as instance k.
layout(std430, binding = 1) readonly buffer Normals { vec4 normal_cam[]; };

layout(location = 0) flat out uint v_face;
layout(location = 1) out vec3 v_p_cam;      // camera-frame point, perspective-correct per pixel
layout(location = 2) flat out vec3 v_n_cam;  // face normal in the camera frame

void main() {
  vec4 p = pc.T_cam_world * vec4(in_position, 1.0);
  float w = pc.viewport.x, h = pc.viewport.y, n = pc.viewport.z, f = pc.viewport.w;
  gl_Position = vec4((2.0 * pc.intrinsics.x * p.x + (2.0 * (pc.intrinsics.z + 0.5) - w) * p.z) / w,
                     (2.0 * pc.intrinsics.y * p.y + (2.0 * (pc.intrinsics.w + 0.5) - h) * p.z) / h,
                     f * (p.z - n) / (f - n), p.z);
  v_face = in_face;
  v_p_cam = p.xyz;
  v_n_cam = normal_cam[uint(gl_InstanceIndex) * uint(pc.stereo.z) + in_face].xyz;
}
