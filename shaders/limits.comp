#version 450
// Sensor limits per pixel (range, incidence, stereo condition) and measurable pixels per face.
layout(local_size_x = 16, local_size_y = 16) in;

layout(binding = 0, r32ui) uniform readonly uimage2D left_face;
layout(binding = 1, r32f) uniform readonly image2D left_depth;
layout(binding = 2, r32f) uniform readonly image2D right_depth;
layout(std430, binding = 3) readonly buffer Normals { vec4 normal_cam[]; };  // per face index
layout(std430, binding = 4) readonly buffer Ids { uint face_id[]; };        // per face index
layout(std430, binding = 5) writeonly buffer OutFace { uint out_face[]; };
layout(std430, binding = 6) writeonly buffer OutDepth { float out_depth[]; };
layout(std430, binding = 7) buffer OutFlags { uint out_flags[]; };
layout(std430, binding = 8) buffer Counts { uint counts[]; };

layout(push_constant) uniform Push {
  vec4 intrinsics;  // fx, fy, cx, cy
  vec4 range;       // range_min_m, range_max_m, cos(incidence_max), baseline_m
  vec4 stereo;      // depth tolerance at 1 m, stereo check on (1) / off (0), min face pixels, pass (0 limits, 1 size)
  ivec4 size;       // width, height
} pc;

const uint kNone = 0xFFFFFFFFu;
const uint kMeasurable = 1u, kOutOfRange = 2u, kGrazing = 4u, kStereoShadow = 8u, kTooSmall = 16u;

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= pc.size.x || px.y >= pc.size.y) return;
  uint k = uint(px.y * pc.size.x + px.x);
  uint f = imageLoad(left_face, px).r;

  if (pc.stereo.w > 0.5) {  // second pass: the minimum-size rule needs every face's count
    if (f != kNone && out_flags[k] == kMeasurable && counts[f] < uint(pc.stereo.z)) out_flags[k] = kTooSmall;
    return;
  }
  if (f == kNone) {
    out_face[k] = kNone;
    out_depth[k] = uintBitsToFloat(0x7F800000u);
    out_flags[k] = 0u;
    return;
  }
  float z = imageLoad(left_depth, px).r;
  out_face[k] = face_id[f];
  out_depth[k] = z;
  vec3 p = vec3((float(px.x) - pc.intrinsics.z) / pc.intrinsics.x * z,
                (float(px.y) - pc.intrinsics.w) / pc.intrinsics.y * z, z);
  uint flags = 0u;
  if (z < pc.range.x || z > pc.range.y) flags |= kOutOfRange;
  if (-dot(normal_cam[f].xyz, normalize(p)) < pc.range.z) flags |= kGrazing;
  if (pc.stereo.y > 0.5) {
    float ur = pc.intrinsics.x * (p.x - pc.range.w) / z + pc.intrinsics.z;
    int ir = int(floor(ur + 0.5));
    bool seen = false;
    if (ir >= 0 && ir < pc.size.x) {
      float zr = imageLoad(right_depth, ivec2(ir, px.y)).r;
      float tol = pc.stereo.x * max(1.0, z * z);
      seen = zr >= z - tol && !isinf(zr);
    }
    if (!seen) flags |= kStereoShadow;
  }
  if (flags == 0u) {
    flags = kMeasurable;
    atomicAdd(counts[f], 1u);
  }
  out_flags[k] = flags;
}
