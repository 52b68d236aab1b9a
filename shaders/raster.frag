#version 450
// Face index and metric depth (camera z, perspective-correct) of the front-most face.
layout(location = 0) flat in uint v_face;
layout(location = 1) in float v_depth;
layout(location = 0) out uint out_face;
layout(location = 1) out float out_depth;

void main() {
  out_face = v_face;
  out_depth = v_depth;
}
