// sitescan's 3D view: map points as screen-space squares, coloured by height, intensity or the
// object box they lie in; lines (trajectory, path, boxes) with their own colour; a blit of the
// offscreen target.

const MAX_OBJECTS: u32 = 64u;

struct Camera {
    view_proj: mat4x4<f32>,
    // x: point size (px), y: colour mode (0 height, 1 intensity, 2 object), z: low end, w: high
    // end.
    params: vec4<f32>,
    // x, y: target size (px); z: how many object boxes.
    viewport: vec4<f32>,
    // Per box: (centre x, centre y, cos yaw, sin yaw), (half length, half depth, bottom, top).
    objects: array<vec4<f32>, 128>,
    object_colors: array<vec4<f32>, 64>,
};

@group(0) @binding(0) var<uniform> cam: Camera;

struct Varyings {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
};

// Turbo colour map (Mikhailov 2019), polynomial fit.
fn turbo(t_in: f32) -> vec3<f32> {
    let t = clamp(t_in, 0.0, 1.0);
    let r = 0.13572138 + t * (4.61539260 + t * (-42.66032258 + t * (132.13108234 + t * (-152.94239396 + t * 59.28637943))));
    let g = 0.09140261 + t * (2.19418839 + t * (4.84296658 + t * (-14.18503333 + t * (4.27729857 + t * 2.82956604))));
    let b = 0.10667330 + t * (12.64194608 + t * (-60.58204836 + t * (110.36276771 + t * (-89.90310912 + t * 27.34824973))));
    return clamp(vec3<f32>(r, g, b), vec3<f32>(0.0), vec3<f32>(1.0));
}

@vertex
fn vs_point(@builtin(vertex_index) vi: u32, @location(0) p: vec4<f32>) -> Varyings {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    var clip = cam.view_proj * vec4<f32>(p.xyz, 1.0);
    let c = corners[vi];
    // A square of `params.x` pixels: half size in NDC is size / viewport.
    clip.x += c.x * cam.params.x / cam.viewport.x * clip.w;
    clip.y += c.y * cam.params.x / cam.viewport.y * clip.w;
    var value = p.z;
    if (cam.params.y > 0.5 && cam.params.y < 1.5) {
        value = p.w;
    }
    let t = (value - cam.params.z) / max(cam.params.w - cam.params.z, 1e-6);
    var color = turbo(t);
    if (cam.params.y > 1.5) {
        // Grey shaded by height, unless the point lies in one of the object boxes.
        color = vec3<f32>(0.25 + 0.35 * clamp(t, 0.0, 1.0));
        let n = min(u32(cam.viewport.z), MAX_OBJECTS);
        for (var i = 0u; i < n; i = i + 1u) {
            let a = cam.objects[2u * i];
            let b = cam.objects[2u * i + 1u];
            let d = p.xy - a.xy;
            let u = d.x * a.z + d.y * a.w;
            let v = -d.x * a.w + d.y * a.z;
            if (abs(u) <= b.x && abs(v) <= b.y && p.z >= b.z && p.z <= b.w) {
                color = cam.object_colors[i].rgb;
                break;
            }
        }
    }
    var out: Varyings;
    out.clip = clip;
    out.color = vec4<f32>(color, 1.0);
    return out;
}

@vertex
fn vs_line(@location(0) p: vec3<f32>, @location(1) color: vec4<f32>) -> Varyings {
    var out: Varyings;
    out.clip = cam.view_proj * vec4<f32>(p, 1.0);
    out.color = color;
    return out;
}

@fragment
fn fs_color(v: Varyings) -> @location(0) vec4<f32> {
    return v.color;
}

// ---- blit of the offscreen colour target into egui's pass ----------------------------------

@group(0) @binding(0) var blit_tex: texture_2d<f32>;
@group(0) @binding(1) var blit_sampler: sampler;

struct BlitVaryings {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_blit(@builtin(vertex_index) vi: u32) -> BlitVaryings {
    // One triangle that covers the viewport.
    let x = f32((vi << 1u) & 2u);
    let y = f32(vi & 2u);
    var out: BlitVaryings;
    out.clip = vec4<f32>(x * 2.0 - 1.0, 1.0 - y * 2.0, 0.0, 1.0);
    out.uv = vec2<f32>(x, y);
    return out;
}

@fragment
fn fs_blit(v: BlitVaryings) -> @location(0) vec4<f32> {
    return textureSample(blit_tex, blit_sampler, v.uv);
}
