// Diffuse shading into an RGBA8 target and linear camera-frame depth, bit-cast into an
// R32Uint target (the one depth readback path that works on Vulkan and GL alike).

struct Camera {
    view_proj: mat4x4<f32>,
    view: mat4x4<f32>,
    light_dir: vec4<f32>,
};

struct Model {
    model: mat4x4<f32>,
    color: vec4<f32>,
};

@group(0) @binding(0) var<uniform> cam: Camera;
// One batch of parts: a vertex's `part` indexes it (the renderer's PARTS_PER_BATCH).
@group(1) @binding(0) var<uniform> parts: array<Model, 128>;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) depth: f32,
    @location(2) @interpolate(flat) color: vec4<f32>,
};

@vertex
fn vs_main(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>, @location(2) part: u32) -> VsOut {
    let obj = parts[part];
    let world = obj.model * vec4<f32>(position, 1.0);
    var out: VsOut;
    out.clip = cam.view_proj * world;
    out.normal = (obj.model * vec4<f32>(normal, 0.0)).xyz;
    out.depth = (cam.view * world).z;
    out.color = obj.color;
    return out;
}

struct FsOut {
    @location(0) color: vec4<f32>,
    @location(1) depth: u32,
};

@fragment
fn fs_main(in: VsOut) -> FsOut {
    // Meshes are drawn two-sided and their normals may face either way: light both sides alike.
    let diffuse = abs(dot(normalize(in.normal), cam.light_dir.xyz));
    let shade = 0.35 + 0.65 * diffuse;
    var out: FsOut;
    out.color = vec4<f32>(in.color.rgb * shade, 1.0);
    out.depth = bitcast<u32>(in.depth);
    return out;
}
