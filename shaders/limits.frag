#version 450
// Left camera: face index and the sensor limits of the front-most face per pixel.
// Limits run here rather than in a compute pass: lavapipe shades fragments on all its raster
// threads, and only the surviving (front-most) fragment's result is kept by the depth test.
layout(early_fragment_tests) in;

layout(location = 0) flat in uint v_face;
layout(location = 1) in vec3 v_p_cam;
layout(location = 2) flat in vec3 v_n_cam;
layout(location = 0) out uint out_packed;  // face index (bits 0-26) | limit flags << 27

layout(binding = 0) uniform sampler2D right_zbuffer;  // D32 of the right camera

layout(push_constant) uniform Push {
  mat4 T_cam_world;
  vec4 intrinsics;  // fx, fy, cx, cy
  vec4 viewport;    // width, height, near_m, far_m
  vec4 range;       // range_min_m, range_max_m, cos(incidence_max), baseline_m
  vec4 stereo;      // depth tolerance at 1 m, stereo check on (1) / off (0), faces per view,
                    // x of the view's first column in the framebuffer (an atlas of views; else 0)
} pc;

const uint kMeasurable = 1u, kOutOfRange = 2u, kGrazing = 4u, kStereoShadow = 8u;

void main() {
  vec3 p = v_p_cam;
  float z = p.z;
  uint flags = 0u;
  if (z < pc.range.x || z > pc.range.y) flags |= kOutOfRange;
  if (-dot(v_n_cam, p) < pc.range.z * length(p)) flags |= kGrazing;
  if (pc.stereo.y > 0.5) {
    // The right camera sits baseline_m along +x: the point appears fx * baseline / z pixels left.
    // Columns count from the view's own first column: in an atlas the right view sits in the same tile.
    int x0 = int(pc.stereo.w);
    int ir = int(floor(gl_FragCoord.x - float(x0) - 0.5 - pc.intrinsics.x * pc.range.w / z + 0.5));
    bool seen = false;
    if (ir >= 0 && ir < int(pc.viewport.x)) {
      float d = texelFetch(right_zbuffer, ivec2(x0 + ir, int(gl_FragCoord.y)), 0).r;
      float n = pc.viewport.z, f = pc.viewport.w;
      float zr = f * n / (f - d * (f - n));  // inverse of the vertex shader's depth mapping
      seen = d < 1.0 && zr >= z - pc.stereo.x * max(1.0, z * z);
    }
    if (!seen) flags |= kStereoShadow;
  }
  out_packed = v_face | ((flags == 0u ? kMeasurable : flags) << 27);
}
