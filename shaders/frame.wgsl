// The per-frame uniform of the scene shaders (line.wgsl, mesh.wgsl): their pipelines put this
// file in front of theirs (WGSL has no includes). Mirrors `FrameUniform` in app/src/render/mod.rs.

struct Frame {
    clip_from_world: mat4x4<f32>,
    eye_world: vec4<f32>,
    // Direction towards the key light, world frame (w unused).
    light_dir_world: vec4<f32>,
    // x: ambient, y: key, z: fill, w: specular strength.
    light_levels: vec4<f32>,
};

@group(0) @binding(0) var<uniform> frame: Frame;
