// The synthetic Xtion's one pass: colour (Lambert + ambient + a Blinn-Phong highlight over a
// procedural pattern, with can ends, bottle caps and fruit stems drawn over it), metric depth
// along the optical axis, the instance id, and the cosine of the viewing angle.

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

// What the fragment shader needs of an item. It comes to the fragments as flat inputs, set
// once per triangle, rather than from the storage buffer: software rasterisers such as
// lavapipe gather a storage read per pixel, which made it most of a frame's shading.
struct Look {
    // colour rgb, gloss
    colour: vec4<f32>,
    // accent rgb, pattern (0 plain, 1 band, 2 stripes, 3 checker, 4 speckle, 5 seams)
    accent: vec4<f32>,
    // pattern scale (m), height of the shape's centre (m), id, lid radius (m)
    params: vec4<f32>,
    // lid rgb (both ends of a can), lid kind (0 none, 1 drink can, 2 food can)
    lid: vec4<f32>,
    // stem rgb, stem radius (m; 0: none)
    stem: vec4<f32>,
    // cap rgb, height where a bottle's cap begins (m; 0: none)
    cap: vec4<f32>,
}

struct Item {
    model: mat4x4<f32>,
    look: Look,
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
    @location(3) local: vec3<f32>,
    @location(4) normal_model: vec3<f32>,
    @location(5) @interpolate(flat) colour: vec4<f32>,
    @location(6) @interpolate(flat) accent: vec4<f32>,
    @location(7) @interpolate(flat) params: vec4<f32>,
    @location(8) @interpolate(flat) lid: vec4<f32>,
    @location(9) @interpolate(flat) stem: vec4<f32>,
    @location(10) @interpolate(flat) cap: vec4<f32>,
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
    out.colour = it.look.colour;
    out.accent = it.look.accent;
    out.params = it.look.params;
    out.lid = it.look.lid;
    out.stem = it.look.stem;
    out.cap = it.look.cap;
    out.local = v.position;
    out.normal_model = v.normal;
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

fn pattern_mix(it: Look, uv: vec2<f32>, local: vec3<f32>) -> f32 {
    let kind = u32(it.accent.w + 0.5);
    let scale = max(it.params.x, 1e-4);
    if kind == 1u {
        return select(0.0, 1.0, abs(local.z - it.params.y) < 0.5 * scale);
    }
    if kind == 2u {
        return select(0.0, 1.0, fract(uv.x / scale) < 0.5);
    }
    if kind == 3u {
        let c = floor(uv / scale);
        return select(0.0, 1.0, (i32(c.x) + i32(c.y)) % 2 == 0);
    }
    if kind == 4u {
        // Cells of space, not of the texture: texture cells converge at a lathe's poles and
        // would draw streaks radiating from a fruit's top instead of scattered dots.
        let cell = floor(local / scale);
        return select(0.0, 1.0, hash(cell.xy + 17.0 * cell.z) > 0.7);
    }
    if kind == 5u {
        let c = abs(local - vec3<f32>(0.0, 0.0, it.params.y));
        return select(0.0, 1.0, min(c.x, min(c.y, c.z)) < 0.5 * scale);
    }
    return 0.0;
}

// A can's ends, as a shade of the lid colour at a point (model xy) of the top or bottom face.
fn lid_colour(it: Look, xy: vec2<f32>, top: bool) -> vec3<f32> {
    let q = xy / max(it.params.w, 1e-4);
    let r = length(q);
    let drink_can = u32(it.lid.w + 0.5) == 1u;
    var shade = 1.0;
    if drink_can && !top {
        // A drink can's domed base: the standing ring around it.
        if r > 0.85 {
            shade = 1.1;
        } else {
            shade = select(0.85, 0.6, abs(r - 0.62) < 0.05);
        }
    } else if drink_can {
        // The neck slopes in to the chime; inside it the recessed panel, the tab over the
        // rivet and the score line around the opening.
        if r > 0.8 {
            shade = 0.7;
        } else if r > 0.72 {
            shade = 1.25;
        } else {
            shade = 0.9;
            if length((q - vec2<f32>(0.0, 0.12)) / vec2<f32>(0.14, 0.26)) < 1.0 {
                shade = 1.15;
            }
            if abs(length((q - vec2<f32>(0.0, -0.36)) / vec2<f32>(0.28, 0.2)) - 1.0) < 0.18 {
                shade = 0.5;
            }
        }
    } else {
        // The rolled rim, then concentric stiffening rings.
        if r > 0.9 {
            shade = 1.25;
        } else {
            shade = select(0.7, 1.0, fract(r / 0.18) < 0.5);
        }
    }
    return it.lid.rgb * shade;
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> FragmentOut {
    let it = Look(in.colour, in.accent, in.params, in.lid, in.stem, in.cap);
    var n = normalize(in.normal_world);
    if !front {
        n = -n;
    }
    var base = mix(it.colour.rgb, it.accent.rgb, pattern_mix(it, in.uv, in.local));
    let normal_z = normalize(in.normal_model).z;
    if it.lid.w > 0.5 && abs(normal_z) > 0.9 {
        base = lid_colour(it, in.local.xy, normal_z > 0.0);
    }
    if it.cap.w > 0.0 && in.local.z > it.cap.w {
        base = it.cap.rgb;
    }
    // A stem at the top of the axis, its cavity's shadow around it.
    let from_axis = length(in.local.xy);
    if it.stem.w > 0.0 && in.local.z > it.params.y && from_axis < 3.0 * it.stem.w {
        if from_axis < it.stem.w {
            base = it.stem.rgb;
        } else {
            base = base * mix(0.5, 1.0, (from_axis - it.stem.w) / (2.0 * it.stem.w));
        }
    }
    let to_light = normalize(camera.light.xyz);
    let lambert = max(dot(n, to_light), 0.0) * camera.light.w;
    // The viewing ray in world frame: from the camera centre through the point.
    let view_rot = mat3x3<f32>(camera.view[0].xyz, camera.view[1].xyz, camera.view[2].xyz);
    let ray_world = transpose(view_rot) * normalize(in.p_camera);
    let halfway = normalize(to_light - ray_world);
    let highlight = select(0.0, pow(max(dot(n, halfway), 0.0), 24.0), lambert > 0.0);
    let lit = base * (camera.light_colour.w + lambert * camera.light_colour.rgb)
        + it.colour.w * highlight * camera.light.w * camera.light_colour.rgb;
    var out: FragmentOut;
    out.colour = vec4<f32>(clamp(lit, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);
    out.depth = in.p_camera.z;
    out.id = u32(it.params.z);
    out.cos_view = abs(dot(n, ray_world));
    return out;
}
