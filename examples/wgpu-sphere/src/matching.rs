//! The `--match-preview` look: the picture `wrinkle preview --mode bump`
//! draws of the same shader, rendered by the GPU.
//!
//! It reproduces, by value, the preview's sphere (radius 0.5, `--tiling
//! 1,1`: u = s, v = t as in `runtime/src/render/shapes.rs`, with the same
//! P_u and P_v), its default camera (`camera.rs`: 30° vertical field of
//! view, elevation 15°, azimuth 0, fitting distance), the studio lights,
//! hemispherical ambient, Blinn-Phong highlight and Fresnel sky reflection
//! (`shade.rs`, `env.rs`), one sample per pixel at the pixel centre, and
//! the sRGB encoding. The mesh is drawn slightly larger than the sphere so
//! that it covers every pixel the sphere does; each fragment casts its
//! pixel's camera ray at the exact sphere (as the preview does), discards
//! a miss and shades the hit. Misses show the clear colour, i.e. the
//! preview's `--background #050508`.
//!
//! The constants below are copies of the preview's, not imports: this
//! crate does not depend on the runtime (its test does, and compares).

/// Radius of the preview's default sphere.
pub const SPHERE_RADIUS: f32 = 0.5;
/// The preview's default vertical field of view and sphere elevation.
pub const FOV_DEG: f32 = 30.0;
pub const ELEVATION_DEG: f32 = 15.0;

/// The preview options that give the same picture, as `wrinkle preview`
/// arguments (after the shader file and `--size`).
pub const PREVIEW_ARGS: &str = "--mode bump --spp 1 --tiling 1,1 --background #050508";

/// The scene uniform of [`MATCH_WGSL`] (`@group(1) @binding(0)`), in WGSL
/// uniform layout: every vector padded to a `vec4`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SceneUniform {
    /// Column-major world → clip matrix of the camera.
    pub view_proj: [[f32; 4]; 4],
    pub eye: [f32; 4],
    pub forward: [f32; 4],
    pub right: [f32; 4],
    pub up: [f32; 4],
    /// tan(fov/2), aspect, width, height.
    pub lens: [f32; 4],
    /// Unit directions towards the lights, and their linear colours.
    pub light_direction: [[f32; 4]; 3],
    pub light_color: [[f32; 4]; 3],
    /// Mean sky and ground radiance (the hemispherical ambient light).
    pub sky_mean: [f32; 4],
    pub ground_mean: [f32; 4],
}

pub const SCENE_GROUP: u32 = 1;
pub const SCENE_BINDING: u32 = 0;

type V3 = [f32; 3];

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn scale(k: f32, a: V3) -> V3 {
    [k * a[0], k * a[1], k * a[2]]
}

fn dot(a: V3, b: V3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalize(a: V3) -> V3 {
    scale(1.0 / dot(a, a).sqrt(), a)
}

fn lerp(a: V3, b: V3, t: f32) -> V3 {
    add(scale(1.0 - t, a), scale(t, b))
}

fn pad(a: V3) -> [f32; 4] {
    [a[0], a[1], a[2], 0.0]
}

/// The procedural sky of `env.rs` (its defaults), linear radiance from `d`.
pub fn sky_radiance(d: V3) -> V3 {
    const ZENITH: V3 = [0.18, 0.32, 0.70];
    const HORIZON: V3 = [0.75, 0.80, 0.90];
    const GROUND_HORIZON: V3 = [0.30, 0.27, 0.24];
    const NADIR: V3 = [0.10, 0.09, 0.08];
    let y = d[1];
    if y >= 0.0 {
        let k = 1.0 - y;
        lerp(HORIZON, ZENITH, 1.0 - k * k * k)
    } else {
        let k = 1.0 + y;
        let ground = lerp(GROUND_HORIZON, NADIR, 1.0 - k * k);
        lerp(HORIZON, ground, (-y * 40.0).min(1.0))
    }
}

/// Mean sky radiance over `lo..hi` in y (uniform in y is uniform in solid
/// angle), integrated with the same 256 samples as `Environment::sky`.
fn band_mean(lo: f32, hi: f32) -> V3 {
    let steps = 256;
    let mut sum = [0.0; 3];
    for i in 0..steps {
        let y = lo + (hi - lo) * (i as f32 + 0.5) / steps as f32;
        sum = add(sum, sky_radiance([(1.0 - y * y).max(0.0).sqrt(), y, 0.0]));
    }
    scale(1.0 / steps as f32, sum)
}

/// The scene uniform for a `width`×`height` image: the preview's default
/// framing of its sphere and its studio lights.
pub fn scene(width: u32, height: u32) -> SceneUniform {
    let aspect = width as f32 / height as f32;
    // camera::fitting_distance and Camera::orbit (azimuth 0).
    let half_v = 0.5 * FOV_DEG.to_radians();
    let half_h = (half_v.tan() * aspect).atan();
    let distance = 1.12 * SPHERE_RADIUS / half_v.min(half_h).max(1e-3).sin();
    let (se, ce) = ELEVATION_DEG.to_radians().sin_cos();
    let eye = scale(distance, [0.0, se, ce]);
    let forward = normalize(scale(-1.0, eye));
    let right = normalize(cross(forward, [0.0, 1.0, 0.0]));
    let up = cross(right, forward);
    let tan_half_fov = half_v.tan();

    // Lighting::studio.
    let back = scale(-1.0, forward);
    let dir =
        |r: f32, u: f32, b: f32| normalize(add(add(scale(r, right), scale(u, up)), scale(b, back)));
    let light_direction = [
        dir(-0.75, 0.65, 0.55),
        dir(0.9, 0.15, 0.6),
        dir(0.3, 0.6, -1.0),
    ];
    let light_color = [
        scale(0.85, [1.0, 0.95, 0.88]),
        scale(0.25, [0.75, 0.82, 1.0]),
        [0.3; 3],
    ];

    // Clip = (d·right / (tan·aspect), d·up / tan, depth, d·forward) for
    // d = p − eye, so NDC agrees with Camera::project; depth maps
    // NEAR..FAR to 0..1.
    const NEAR: f32 = 0.1;
    const FAR: f32 = 100.0;
    let depth_scale = FAR / (FAR - NEAR);
    let rows = [
        scale(1.0 / (tan_half_fov * aspect), right),
        scale(1.0 / tan_half_fov, up),
        scale(depth_scale, forward),
        forward,
    ];
    let offsets = [
        -dot(rows[0], eye),
        -dot(rows[1], eye),
        -dot(rows[2], eye) - depth_scale * NEAR,
        -dot(rows[3], eye),
    ];
    let mut view_proj = [[0.0; 4]; 4];
    for (r, (row, offset)) in rows.iter().zip(offsets).enumerate() {
        for c in 0..3 {
            view_proj[c][r] = row[c];
        }
        view_proj[3][r] = offset;
    }

    SceneUniform {
        view_proj,
        eye: pad(eye),
        forward: pad(forward),
        right: pad(right),
        up: pad(up),
        lens: [tan_half_fov, aspect, width as f32, height as f32],
        light_direction: light_direction.map(pad),
        light_color: light_color.map(pad),
        sky_mean: pad(band_mean(0.0, 1.0)),
        ground_mean: pad(band_mean(-1.0, 0.0)),
    }
}

/// The `--match-preview` stages, appended (with [`crate::SPHERE_WGSL`]) to
/// the generated module.
pub const MATCH_WGSL: &str = r#"
struct Scene {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    forward: vec4<f32>,
    right: vec4<f32>,
    up: vec4<f32>,
    lens: vec4<f32>,
    light_direction: array<vec4<f32>, 3>,
    light_color: array<vec4<f32>, 3>,
    sky_mean: vec4<f32>,
    ground_mean: vec4<f32>,
}

@group(1) @binding(0)
var<uniform> scene: Scene;

const SPHERE_RADIUS: f32 = 0.5;
// The unit mesh's flat faces lie up to 0.15% inside the sphere: 1% larger,
// it covers every pixel whose ray hits the sphere.
const MESH_SCALE: f32 = 1.01;
const PI: f32 = 3.14159265;
const TAU: f32 = 6.28318531;
const AMBIENT_SCALE: f32 = 0.35;
const SPECULAR: f32 = 0.2;
const REFLECTIVITY: f32 = 0.6;

@vertex
fn vs_match(vertex: VertexIn) -> @builtin(position) vec4<f32> {
    return scene.view_proj * vec4(vertex.position * (SPHERE_RADIUS * MESH_SCALE), 1.0);
}

fn sky(d: vec3<f32>) -> vec3<f32> {
    let zenith = vec3(0.18, 0.32, 0.70);
    let horizon = vec3(0.75, 0.80, 0.90);
    let ground_horizon = vec3(0.30, 0.27, 0.24);
    let nadir = vec3(0.10, 0.09, 0.08);
    let y = d.y;
    if y >= 0.0 {
        let k = 1.0 - y;
        return mix(horizon, zenith, 1.0 - k * k * k);
    }
    let k = 1.0 + y;
    let ground = mix(ground_horizon, nadir, 1.0 - k * k);
    return mix(horizon, ground, min(-y * 40.0, 1.0));
}

fn srgb_decode(c: f32) -> f32 {
    if c <= 0.04045 {
        return c / 12.92;
    }
    return pow((c + 0.055) / 1.055, 2.4);
}

fn srgb_encode(x: f32) -> f32 {
    if x <= 0.0031308 {
        return 12.92 * x;
    }
    return 1.055 * pow(x, 1.0 / 2.4) - 0.055;
}

fn pow40(x: f32) -> f32 {
    let x2 = x * x;
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let x32 = x8 * x8 * x8 * x8;
    return x32 * x8;
}

@fragment
fn fs_match(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    // Camera::ray_dir through this pixel's centre.
    let x = frag.x / scene.lens.z;
    let y = frag.y / scene.lens.w;
    let sx = (2.0 * x - 1.0) * scene.lens.x * scene.lens.y;
    let sy = (1.0 - 2.0 * y) * scene.lens.x;
    let dir = normalize(scene.forward.xyz + sx * scene.right.xyz + sy * scene.up.xyz);

    // The nearer hit on the sphere, from the ray's closest approach (more
    // precise in f32 than the quadratic formula near the silhouette).
    let origin = scene.eye.xyz;
    let t_mid = -dot(origin, dir);
    let closest = origin + t_mid * dir;
    let h2 = SPHERE_RADIUS * SPHERE_RADIUS - dot(closest, closest);
    if h2 < 0.0 {
        discard;
    }
    let n_geo = normalize(origin + (t_mid - sqrt(h2)) * dir);
    let p = n_geo * SPHERE_RADIUS;

    // shapes.rs: s around y (0.5 facing +z), t from the south pole, and
    // their tangents P_s = 2π (z, 0, −x), P_t = π (−x y/ρ, ρ, −z y/ρ).
    let rho = length(p.xz);
    var s = atan2(-p.x, -p.z) / TAU;
    if s < 0.0 {
        s += 1.0;
    }
    let t = atan2(n_geo.y, rho / SPHERE_RADIUS) / PI + 0.5;
    let dpdu = TAU * vec3(p.z, 0.0, -p.x);
    var dpdv = PI * vec3(-p.x * p.y / rho, rho, -p.z * p.y / rho);
    if rho <= 1e-7 * SPHERE_RADIUS {
        let phi = TAU * s;
        dpdv = PI * SPHERE_RADIUS * select(-1.0, 1.0, n_geo.y >= 0.0) * vec3(sin(phi), 0.0, cos(phi));
    }
    let uv = vec2(s, t);
    var n = bump_normal(n_geo, dpdu, dpdv, uv);
    if dot(n, n) == 0.0 {
        n = n_geo;
    }
    let c = clamp(albedo(uv), vec3(0.0), vec3(1.0));
    let base = vec3(srgb_decode(c.x), srgb_decode(c.y), srgb_decode(c.z));

    // shade.rs: hemispherical ambient, three lights with Blinn-Phong
    // highlights, then the Fresnel-weighted sky reflection.
    let view = -dir;
    var diffuse = mix(scene.ground_mean.xyz, scene.sky_mean.xyz, clamp(0.5 + 0.5 * n.y, 0.0, 1.0)) * AMBIENT_SCALE;
    var highlight = vec3(0.0);
    for (var i = 0; i < 3; i++) {
        let l = scene.light_direction[i].xyz;
        let colour = scene.light_color[i].xyz;
        let ndl = dot(n, l);
        if ndl <= 0.0 || dot(n_geo, l) <= 0.0 {
            continue;
        }
        diffuse += ndl * colour;
        let hv = l + view;
        let h = select(vec3(0.0), normalize(hv), dot(hv, hv) > 0.0);
        highlight += SPECULAR * pow40(max(dot(n, h), 0.0)) * colour;
    }
    var colour = base * diffuse + highlight;
    let k = 1.0 - clamp(dot(n, view), 0.0, 1.0);
    let fresnel = 0.04 + 0.96 * k * k * k * k * k;
    var r = dir - 2.0 * dot(n, dir) * n;
    let below = dot(r, n_geo);
    if below < 0.0 {
        r -= 2.0 * below * n_geo;
    }
    colour += REFLECTIVITY * fresnel * sky(r);
    let linear = clamp(colour, vec3(0.0), vec3(1.0));
    return vec4(srgb_encode(linear.x), srgb_encode(linear.y), srgb_encode(linear.z), 1.0);
}
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_view_projection_puts_the_sphere_centre_mid_image() {
        let scene = scene(256, 256);
        let m = scene.view_proj;
        // The origin maps to column 3; the camera looks at it.
        let clip = m[3];
        assert!(clip[0].abs() < 1e-5 && clip[1].abs() < 1e-5, "{clip:?}");
        let depth = clip[2] / clip[3];
        assert!((0.0..1.0).contains(&depth), "depth {depth}");
        // The fitted sphere's top touches y = 1.12⁻¹ of the half height
        // (roughly: perspective makes it a little larger).
        let top = [0.0, SPHERE_RADIUS, 0.0];
        let w: f32 = (0..3).map(|c| m[c][3] * top[c]).sum::<f32>() + m[3][3];
        let y: f32 = ((0..3).map(|c| m[c][1] * top[c]).sum::<f32>() + m[3][1]) / w;
        assert!((0.8..1.0).contains(&y), "top of the sphere at NDC y {y}");
    }

    #[test]
    fn the_sky_means_are_between_horizon_and_zenith() {
        let sky = band_mean(0.0, 1.0);
        assert!(sky[2] > 0.7 && sky[2] < 0.9, "{sky:?}");
        let ground = band_mean(-1.0, 0.0);
        assert!(ground[0] < 0.3, "{ground:?}");
    }
}
