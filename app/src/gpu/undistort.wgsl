// Undistortion preview: output pixel -> pinhole ray -> source model forward ->
// bilinear sample, the same math as gyrolens_core::undistort (f32 here).
// Stabilized, the ray is first turned by the rotation of the line it lands on
// and the stabilizers' shift and roll applied after the lens, the same math
// as gyrolens_core::stabilize::plan (the line found three times over).
// Also the split view (left of the divider: the picture as recorded), the grid
// overlay and the rolling-shutter overlay (rows tinted by readout time, lines
// where IMU/OIS/IBIS samples fall).

struct Params {
    src_k: vec4<f32>,   // source fx, fy, cx, cy (px, at the source size)
    out_k: vec4<f32>,   // output fx, fy, cx, cy
    view: vec4<f32>,    // output px of uv (0, 0), and output px per unit uv
    sizes: vec4<f32>,   // source width, height; output width, height
    model: vec4<f32>,   // kind (0 θ series, 1 tan θ series, 2 OpenCV standard), terms, radial limit (rad), split u
    flags: vec4<f32>,   // grid spacing (0: none), tint (0/1), mark count, vertical readout (0/1)
    style: vec4<f32>,   // mark half width (source px), tint strength, outside grey, outside alpha
    stab: vec4<f32>,    // stabilized (0/1), line count, lines are rows (0/1), unused
    coeffs: array<vec4<f32>, 4>,
    tilt: array<vec4<f32>, 3>,
    marks: array<vec4<f32>, 16>,
    kinds: array<vec4<f32>, 16>,
};

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var source: texture_2d<f32>;
// Per line: rotation rows (xyz) with shift x, shift y and roll cos in w; then roll sin.
@group(0) @binding(2) var lines: texture_2d<f32>;

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

// One triangle that covers the viewport; uv runs 0..1 across it.
@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> VertexOut {
    let uv = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    var out: VertexOut;
    out.position = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
    out.uv = uv;
    return out;
}

fn coefficient(i: u32) -> f32 {
    return p.coeffs[i / 4u][i % 4u];
}

// Σ cᵢ x^(i+1), by Horner.
fn series(x: f32, terms: u32) -> f32 {
    var acc = 0.0;
    for (var i = i32(terms) - 1; i >= 0; i = i - 1) {
        acc = acc * x + coefficient(u32(i));
    }
    return acc * x;
}

// OpenCV's standard model on the z = 1 plane, then the tilt projection.
fn standard(a: f32, b: f32) -> vec2<f32> {
    let r2 = a * a + b * b;
    let radial = (1.0 + r2 * (coefficient(0u) + r2 * (coefficient(1u) + r2 * coefficient(2u))))
        / (1.0 + r2 * (coefficient(3u) + r2 * (coefficient(4u) + r2 * coefficient(5u))));
    let p1 = coefficient(6u);
    let p2 = coefficient(7u);
    let xd = a * radial + 2.0 * p1 * a * b + p2 * (r2 + 2.0 * a * a)
        + coefficient(8u) * r2 + coefficient(9u) * r2 * r2;
    let yd = b * radial + p1 * (r2 + 2.0 * b * b) + 2.0 * p2 * a * b
        + coefficient(10u) * r2 + coefficient(11u) * r2 * r2;
    let t = vec3<f32>(xd, yd, 1.0);
    let w = dot(p.tilt[2].xyz, t);
    let inv = select(1.0, 1.0 / w, w != 0.0);
    return vec2<f32>(dot(p.tilt[0].xyz, t) * inv, dot(p.tilt[1].xyz, t) * inv);
}

// The source pixel a ray (a, b, 1) lands on; z = 0 past the radial limit.
fn project(a: f32, b: f32) -> vec3<f32> {
    let kind = u32(p.model.x);
    let r = sqrt(a * a + b * b);
    if (atan(r) > p.model.z) {
        return vec3<f32>(0.0, 0.0, 0.0);
    }
    var n = vec2<f32>(0.0, 0.0);
    if (kind == 2u) {
        n = standard(a, b);
    } else if (r > 0.0) {
        let x = select(atan(r), r, kind == 1u);
        n = vec2<f32>(a, b) * (series(x, u32(p.model.y)) / r);
    }
    return vec3<f32>(p.src_k.x * n.x + p.src_k.z, p.src_k.y * n.y + p.src_k.w, 1.0);
}

// Texel k of the line transform at fractional line l, linear between lines.
fn line_texel(l: f32, k: i32) -> vec4<f32> {
    let last = max(p.stab.y - 1.0, 0.0);
    let at = clamp(l, 0.0, last);
    let i0 = min(floor(at), max(last - 1.0, 0.0));
    let i1 = min(i0 + 1.0, last);
    let a = textureLoad(lines, vec2<i32>(k, i32(i0)), 0);
    let b = textureLoad(lines, vec2<i32>(k, i32(i1)), 0);
    return mix(a, b, at - i0);
}

// The recorded-picture position a stabilized output pixel shows; z = 0 when its ray misses the lens.
fn stabilized(out_px: vec2<f32>) -> vec3<f32> {
    let ray = vec3<f32>((out_px.x - p.out_k.z) / p.out_k.x, (out_px.y - p.out_k.w) / p.out_k.y, 1.0);
    let rows = p.stab.z > 0.5;
    var line = select(out_px.x, out_px.y, rows);
    var seen = vec3<f32>(0.0, 0.0, 0.0);
    for (var k = 0; k < 3; k = k + 1) {
        let m0 = line_texel(line, 0);
        let m1 = line_texel(line, 1);
        let m2 = line_texel(line, 2);
        let m3 = line_texel(line, 3);
        let r = vec3<f32>(dot(m0.xyz, ray), dot(m1.xyz, ray), dot(m2.xyz, ray));
        if (r.z <= 0.0) {
            return vec3<f32>(0.0, 0.0, 0.0);
        }
        let q = project(r.x / r.z, r.y / r.z);
        if (q.z == 0.0) {
            return q;
        }
        let d = q.xy - p.src_k.zw;
        let c = m2.w;
        let s = m3.x;
        let at = vec2<f32>(c * d.x + s * d.y, -s * d.x + c * d.y) + p.src_k.zw + vec2<f32>(m0.w, m1.w);
        line = select(at.x, at.y, rows);
        seen = vec3<f32>(at, 1.0);
    }
    return seen;
}

// Whether a position lies on the image: up to half a pixel past the edge pixels' centres.
fn inside(pos: vec2<f32>, size: vec2<f32>) -> bool {
    return pos.x >= -0.5 && pos.y >= -0.5 && pos.x <= size.x - 0.5 && pos.y <= size.y - 0.5;
}

// Bilinear sample in OpenCV's pixel convention (pixel centres at integers),
// edge pixels repeated up to half a pixel out (callers check `inside` first).
fn sample_source(pos: vec2<f32>) -> vec4<f32> {
    let size = p.sizes.xy;
    let p0 = clamp(floor(pos), vec2<f32>(0.0), size - 1.0);
    let t = clamp(pos - p0, vec2<f32>(0.0), vec2<f32>(1.0));
    let i0 = vec2<i32>(p0);
    let i1 = vec2<i32>(min(p0 + 1.0, size - 1.0));
    let a = textureLoad(source, vec2<i32>(i0.x, i0.y), 0);
    let b = textureLoad(source, vec2<i32>(i1.x, i0.y), 0);
    let c = textureLoad(source, vec2<i32>(i0.x, i1.y), 0);
    let d = textureLoad(source, vec2<i32>(i1.x, i1.y), 0);
    return mix(mix(a, b, t.x), mix(c, d, t.x), t.y);
}

// Readout time from blue (first row) through green to yellow (last row).
fn readout_colour(t: f32) -> vec3<f32> {
    let blue = vec3<f32>(0.27, 0.35, 0.85);
    let green = vec3<f32>(0.2, 0.72, 0.45);
    let yellow = vec3<f32>(0.99, 0.85, 0.2);
    return select(mix(green, yellow, t * 2.0 - 1.0), mix(blue, green, t * 2.0), t < 0.5);
}

// The app's one palette (theme::IMU_TICK, OIS_TICK, IBIS_TICK), written in
// by the renderer when it loads this shader.
fn mark_colour(kind: f32) -> vec3<f32> {
    if (kind < 0.5) {
        return IMU_COLOUR;
    } else if (kind < 1.5) {
        return OIS_COLOUR;
    }
    return IBIS_COLOUR;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let out_px = p.view.xy + in.uv * p.view.zw;
    var src_px = vec3<f32>(0.0, 0.0, 0.0);
    if (!inside(out_px, p.sizes.zw)) {
        // Outside the output image: nothing (as the CPU undistortion has no pixels there).
    } else if (out_px.x < p.model.w) {
        // Left of the divider: the recorded picture, scaled to the output size.
        src_px = vec3<f32>((out_px + 0.5) * p.sizes.xy / p.sizes.zw - 0.5, 1.0);
    } else if (p.stab.x > 0.5) {
        src_px = stabilized(out_px);
    } else {
        let a = (out_px.x - p.out_k.z) / p.out_k.x;
        let b = (out_px.y - p.out_k.w) / p.out_k.y;
        src_px = project(a, b);
    }
    var colour = vec4<f32>(p.style.z, p.style.z, p.style.z, p.style.w);
    if (src_px.z > 0.0 && inside(src_px.xy, p.sizes.xy)) {
        colour = sample_source(src_px.xy);
        let line = select(src_px.x, src_px.y, p.flags.w > 0.5);
        let lines = select(p.sizes.x, p.sizes.y, p.flags.w > 0.5);
        if (p.flags.y > 0.5) {
            let t = clamp(line / max(lines - 1.0, 1.0), 0.0, 1.0);
            colour = vec4<f32>(mix(colour.rgb, readout_colour(t), p.style.y), colour.a);
        }
        // IMU lines are centred on their row; OIS lines sit just before it
        // and IBIS lines just after, so samples on the same row all show.
        let w = p.style.x;
        for (var i = 0u; i < u32(p.flags.z); i = i + 1u) {
            let d = line - p.marks[i / 4u][i % 4u];
            let kind = p.kinds[i / 4u][i % 4u];
            var hit = abs(d) <= w;
            if (kind > 1.5) {
                hit = d >= 0.0 && d <= 2.0 * w;
            } else if (kind > 0.5) {
                hit = d <= 0.0 && d >= -2.0 * w;
            }
            if (hit) {
                colour = vec4<f32>(mark_colour(kind), 1.0);
            }
        }
    }
    let spacing = p.flags.x;
    if (spacing > 0.0 && inside(out_px, p.sizes.zw)) {
        let pixel = floor(out_px + 0.5);
        let on = pixel - spacing * floor(pixel / spacing);
        let beside = on.x == 1.0 || on.x == spacing - 1.0 || on.y == 1.0 || on.y == spacing - 1.0;
        if (on.x == 0.0 || on.y == 0.0) {
            colour = vec4<f32>(1.0, 64.0 / 255.0, 160.0 / 255.0, 1.0);
        } else if (beside) {
            // A dark outline on both sides (as core::undistort draws it), so
            // the line shows over magenta content too.
            colour = vec4<f32>(colour.rgb * 0.25, 1.0);
        }
    }
    return colour;
}
