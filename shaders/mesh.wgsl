// Lit triangle meshes: the arm's links, the surface, the tool ball, the contact point and the
// force arrows. One draw per mesh instance; the instance carries world_from_mesh (a rigid
// transform, possibly uniformly scaled) and a linear RGBA colour. Lighting: one directional
// key light, a weaker fill from the opposite side, ambient, and a Blinn-Phong highlight;
// two-sided, so thin sheets and the translucent ghost arm read from both sides.
// `frame` comes from frame.wgsl, which the pipeline puts in front of this file.

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) world_from_mesh_0: vec4<f32>,
    @location(3) world_from_mesh_1: vec4<f32>,
    @location(4) world_from_mesh_2: vec4<f32>,
    @location(5) world_from_mesh_3: vec4<f32>,
    @location(6) colour: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let world_from_mesh = mat4x4<f32>(
        v.world_from_mesh_0, v.world_from_mesh_1, v.world_from_mesh_2, v.world_from_mesh_3);
    let world = world_from_mesh * vec4<f32>(v.position, 1.0);
    var out: VertexOut;
    out.clip = frame.clip_from_world * world;
    out.world = world.xyz;
    // Rigid or uniformly scaled: the upper 3x3 maps normals correctly up to length.
    out.normal = (world_from_mesh * vec4<f32>(v.normal, 0.0)).xyz;
    out.colour = v.colour;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let to_eye = normalize(frame.eye_world.xyz - in.world);
    var n = normalize(in.normal);
    if (dot(n, to_eye) < 0.0) {
        n = -n;
    }
    let key = normalize(frame.light_dir_world.xyz);
    let fill = normalize(vec3<f32>(-key.x, -key.y, 0.3));
    let diffuse = frame.light_levels.y * max(dot(n, key), 0.0)
        + frame.light_levels.z * max(dot(n, fill), 0.0);
    let half_vector = normalize(key + to_eye);
    let specular = frame.light_levels.w * pow(max(dot(n, half_vector), 0.0), 48.0);
    let rgb = in.colour.rgb * (frame.light_levels.x + diffuse) + vec3<f32>(specular);
    return vec4<f32>(rgb, in.colour.a);
}
