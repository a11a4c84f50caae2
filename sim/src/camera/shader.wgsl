// The synthetic Xtion's one pass: colour (Lambert + ambient over a procedural pattern), metric
// depth along the optical axis, the instance id, and the cosine of the viewing angle.

struct Camera {
    // World to camera (OpenCV optical frame: x right, y down, z forward), column-major.
    view: mat4x4<f32>,
    // fx, fy, cx, cy
    intrinsics: vec4<f32>,
    // width, height, near, far
    image: vec4<f32>,
    // Light direction (towards the light, world frame) and intensity.
    light: vec4<f32>,
    // Light colour and ambient level.
    light_colour: vec4<f32>,
}

struct Item {
    model: mat4x4<f32>,
    colour: vec4<f32>,
    // accent rgb, pattern (0 plain, 1 band, 2 stripes, 3 checker, 4 speckle)
    accent: vec4<f32>,
    // pattern scale (m), band centre height (m), id, unused
    params: vec4<f32>,
}

@group(0) @binding(0) var<uniform> camera: Camera;
@group(0) @binding(1) var<storage, read> items: array<Item>;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal_world: vec3<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) p_camera: vec3<f32>,
    @location(3) @interpolate(flat) item: u32,
    @location(4) local_z: f32,
}

@vertex
fn vs_main(v: VertexIn, @builtin(instance_index) item: u32) -> VertexOut {
    let it = items[item];
    let p_world = it.model * vec4<f32>(v.position, 1.0);
    let p = (camera.view * p_world).xyz;
    let fx = camera.intrinsics.x;
    let fy = camera.intrinsics.y;
    let cx = camera.intrinsics.z;
    let cy = camera.intrinsics.w;
    let w = camera.image.x;
    let h = camera.image.y;
    let near = camera.image.z;
    let far = camera.image.w;
    // Pixel u = fx X/Z + cx has its centre at framebuffer x = u + 0.5.
    var out: VertexOut;
    out.clip = vec4<f32>(
        2.0 * (fx * p.x + (cx + 0.5) * p.z) / w - p.z,
        p.z - 2.0 * (fy * p.y + (cy + 0.5) * p.z) / h,
        far * (p.z - near) / (far - near),
        p.z,
    );
    out.normal_world = normalize((it.model * vec4<f32>(v.normal, 0.0)).xyz);
    out.uv = v.uv;
    out.p_camera = p;
    out.item = item;
    out.local_z = v.position.z;
    return out;
}

struct FragmentOut {
    @location(0) colour: vec4<f32>,
    @location(1) depth: f32,
    @location(2) id: u32,
    @location(3) cos_view: f32,
}

fn hash(p: vec2<f32>) -> f32 {
    return fract(sin(dot(p, vec2<f32>(127.1, 311.7))) * 43758.5453);
}

fn pattern_mix(it: Item, uv: vec2<f32>, local_z: f32) -> f32 {
    let kind = u32(it.accent.w + 0.5);
    let scale = max(it.params.x, 1e-4);
    if kind == 1u {
        return select(0.0, 1.0, abs(local_z - it.params.y) < 0.5 * scale);
    }
    if kind == 2u {
        return select(0.0, 1.0, fract(uv.x / scale) < 0.5);
    }
    if kind == 3u {
        let c = floor(uv / scale);
        return select(0.0, 1.0, (i32(c.x) + i32(c.y)) % 2 == 0);
    }
    if kind == 4u {
        let cell = floor(uv / scale);
        return select(0.0, 1.0, hash(cell) > 0.7);
    }
    return 0.0;
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> FragmentOut {
    let it = items[in.item];
    var n = normalize(in.normal_world);
    if !front {
        n = -n;
    }
    let base = mix(it.colour.rgb, it.accent.rgb, pattern_mix(it, in.uv, in.local_z));
    let lambert = max(dot(n, normalize(camera.light.xyz)), 0.0) * camera.light.w;
    let lit = base * (camera.light_colour.w + lambert * camera.light_colour.rgb);
    // The viewing ray in world frame: from the camera centre through the point.
    let view_rot = mat3x3<f32>(camera.view[0].xyz, camera.view[1].xyz, camera.view[2].xyz);
    let ray_world = transpose(view_rot) * normalize(in.p_camera);
    var out: FragmentOut;
    out.colour = vec4<f32>(clamp(lit, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);
    out.depth = in.p_camera.z;
    out.id = u32(it.params.z);
    out.cos_view = abs(dot(n, ray_world));
    return out;
}
