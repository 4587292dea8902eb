// Diffuse shading, per vertex (Gouraud), into an RGBA8 target. Depth comes back through the
// depth buffer (fs_colour), or, where the adapter cannot copy that (wgpu's GL backend), as
// linear camera-frame depth bit-cast into a second, R32Uint target (fs_colour_and_depth).

struct Camera {
    view_proj: mat4x4<f32>,
    light_dir: vec4<f32>,
    // x: near, y: far (m).
    depth_range: vec4<f32>,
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
    // Shaded per vertex and interpolated: a software rasteriser's work per fragment grows with
    // the outputs it interpolates and with the fragment shader, so the fragment shader only
    // writes this colour (and, on GL, the depth). Against shading per fragment from an
    // interpolated normal, a frame of the built-in scene took about 15 % less time; colours
    // differ by more than 2 levels on at most 1 % of a view's pixels, near the silhouettes of
    // round surfaces.
    @location(0) color: vec3<f32>,
};

@vertex
fn vs_main(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>, @location(2) part: u32) -> VsOut {
    let obj = parts[part];
    let world = obj.model * vec4<f32>(position, 1.0);
    var out: VsOut;
    out.clip = cam.view_proj * world;
    // Meshes are drawn two-sided and their normals may face either way: light both sides alike.
    let n = normalize((obj.model * vec4<f32>(normal, 0.0)).xyz);
    let diffuse = abs(dot(n, cam.light_dir.xyz));
    out.color = obj.color.rgb * (0.35 + 0.65 * diffuse);
    return out;
}

fn shaded(in: VsOut) -> vec4<f32> {
    return vec4<f32>(in.color, 1.0);
}

@fragment
fn fs_colour(in: VsOut) -> @location(0) vec4<f32> {
    return shaded(in);
}

struct FsOut {
    @location(0) color: vec4<f32>,
    @location(1) depth: u32,
};

@fragment
fn fs_colour_and_depth(in: VsOut) -> FsOut {
    var out: FsOut;
    out.color = shaded(in);
    // A fragment's position.z is its window depth d = n (f - z) / (z (f - n)) on every
    // backend (the renderer's reversed projection; position.w is not: HLSL gives clip w where
    // the others give its reciprocal), so z = f n / (n + d (f - n)), as the host converts the
    // depth buffer.
    let n = cam.depth_range.x;
    let f = cam.depth_range.y;
    out.depth = bitcast<u32>(f * n / (n + in.clip.z * (f - n)));
    return out;
}
