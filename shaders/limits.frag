#version 450
// Left camera: face index, metric depth and the sensor limits of the front-most face per pixel.
// Limits run here rather than in a compute pass: lavapipe shades fragments on all its raster
// threads, and only the surviving (front-most) fragment's result is kept by the depth test.
layout(early_fragment_tests) in;

layout(location = 0) flat in uint v_face;
layout(location = 1) in float v_depth;
layout(location = 0) out uint out_packed;  // face index (bits 0-26) | limit flags << 27
layout(location = 1) out float out_depth;

layout(binding = 0) uniform sampler2D right_zbuffer;                        // D32 of the right camera
layout(std430, binding = 1) readonly buffer Normals { vec4 normal_cam[]; };  // per face index

layout(push_constant) uniform Push {
  mat4 T_cam_world;
  vec4 intrinsics;  // fx, fy, cx, cy
  vec4 viewport;    // width, height, near_m, far_m
  vec4 range;       // range_min_m, range_max_m, cos(incidence_max), baseline_m
  vec4 stereo;      // depth tolerance at 1 m, stereo check on (1) / off (0)
} pc;

const uint kMeasurable = 1u, kOutOfRange = 2u, kGrazing = 4u, kStereoShadow = 8u;

void main() {
  float z = v_depth;
  vec2 ij = floor(gl_FragCoord.xy);  // pixel (i, j); its centre is at u = i, v = j
  vec3 p = vec3((ij.x - pc.intrinsics.z) / pc.intrinsics.x * z, (ij.y - pc.intrinsics.w) / pc.intrinsics.y * z, z);
  uint flags = 0u;
  if (z < pc.range.x || z > pc.range.y) flags |= kOutOfRange;
  if (-dot(normal_cam[v_face].xyz, normalize(p)) < pc.range.z) flags |= kGrazing;
  if (pc.stereo.y > 0.5) {
    float ur = pc.intrinsics.x * (p.x - pc.range.w) / z + pc.intrinsics.z;
    int ir = int(floor(ur + 0.5));
    bool seen = false;
    if (ir >= 0 && ir < int(pc.viewport.x)) {
      float d = texelFetch(right_zbuffer, ivec2(ir, int(ij.y)), 0).r;
      float n = pc.viewport.z, f = pc.viewport.w;
      float zr = f * n / (f - d * (f - n));  // inverse of the vertex shader's depth mapping
      seen = d < 1.0 && zr >= z - pc.stereo.x * max(1.0, z * z);
    }
    if (!seen) flags |= kStereoShadow;
  }
  out_packed = v_face | ((flags == 0u ? kMeasurable : flags) << 27);
  out_depth = z;
}
