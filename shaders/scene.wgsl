// The 3D view: instanced marker spheres, bone cylinders and a ground grid,
// lit with a soft key light and a sky/ground ambient. f32 throughout; the
// core's f64 positions are converted once per frame on the CPU.

struct Uniforms {
    view_proj: mat4x4<f32>,
    // xyz: camera position; w: unused.
    eye: vec4<f32>,
    // xyz: unit up axis of the scene (Y for OpenSim, Z for Vicon/CMU).
    up: vec4<f32>,
    // x: grid half extent, y: grid spacing, z: ground height along `up`.
    grid: vec4<f32>,
    // xyz: grid centre (on the ground).
    grid_centre: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct MeshVertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
};

struct Lit {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec4<f32>,
};

// A sphere instance: centre and radius, then colour.
@vertex
fn vs_sphere(
    v: MeshVertex,
    @location(2) centre_radius: vec4<f32>,
    @location(3) colour: vec4<f32>,
) -> Lit {
    let world = centre_radius.xyz + v.position * centre_radius.w;
    var out: Lit;
    out.clip = u.view_proj * vec4<f32>(world, 1.0);
    out.world = world;
    out.normal = v.normal;
    out.colour = colour;
    return out;
}

// A bone instance: a cylinder of the unit mesh (axis y from 0 to 1, radius
// 1) stretched from `a` to `b`.
@vertex
fn vs_bone(
    v: MeshVertex,
    @location(2) a_radius: vec4<f32>,
    @location(3) b: vec4<f32>,
    @location(4) colour: vec4<f32>,
) -> Lit {
    let a = a_radius.xyz;
    let axis = b.xyz - a;
    let len = length(axis);
    var dir = vec3<f32>(0.0, 1.0, 0.0);
    if len > 1e-6 {
        dir = axis / len;
    }
    // Any two unit vectors perpendicular to the bone.
    var helper = vec3<f32>(1.0, 0.0, 0.0);
    if abs(dir.x) > 0.9 {
        helper = vec3<f32>(0.0, 0.0, 1.0);
    }
    let side = normalize(cross(dir, helper));
    let other = cross(dir, side);
    let r = a_radius.w;
    let world = a + dir * (v.position.y * len) + side * (v.position.x * r) + other * (v.position.z * r);
    var out: Lit;
    out.clip = u.view_proj * vec4<f32>(world, 1.0);
    out.world = world;
    out.normal = normalize(side * v.normal.x + other * v.normal.z + dir * v.normal.y);
    out.colour = colour;
    return out;
}

@fragment
fn fs_lit(in: Lit) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    let up = u.up.xyz;
    // Key light from above and behind the camera, a little to the side.
    let to_eye = normalize(u.eye.xyz - in.world);
    let key = normalize(to_eye + up * 0.8 + cross(up, to_eye) * 0.3);
    let diffuse = max(dot(n, key), 0.0);
    // Sky above, ground below: soft ambient.
    let hemi = 0.5 + 0.5 * dot(n, up);
    let ambient = mix(vec3<f32>(0.22, 0.2, 0.18), vec3<f32>(0.42, 0.45, 0.5), hemi);
    let spec = pow(max(dot(reflect(-key, n), to_eye), 0.0), 24.0) * 0.25;
    let rgb = in.colour.rgb * (ambient + 0.75 * diffuse) + vec3<f32>(spec);
    return vec4<f32>(rgb, in.colour.a);
}

struct GridOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
};

// The ground: two triangles spanning the grid, on the plane normal to `up`.
@vertex
fn vs_grid(@builtin(vertex_index) i: u32) -> GridOut {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let c = corners[i] * u.grid.x;
    let up = u.up.xyz;
    var e1 = vec3<f32>(1.0, 0.0, 0.0);
    if abs(up.x) > 0.9 {
        e1 = vec3<f32>(0.0, 1.0, 0.0);
    }
    let s = normalize(cross(up, e1));
    let t = cross(s, up);
    let centre = u.grid_centre.xyz - up * dot(u.grid_centre.xyz, up) + up * u.grid.z;
    let world = centre + s * c.x + t * c.y;
    var out: GridOut;
    out.clip = u.view_proj * vec4<f32>(world, 1.0);
    out.world = world;
    return out;
}

@fragment
fn fs_grid(in: GridOut) -> @location(0) vec4<f32> {
    let up = u.up.xyz;
    var e1 = vec3<f32>(1.0, 0.0, 0.0);
    if abs(up.x) > 0.9 {
        e1 = vec3<f32>(0.0, 1.0, 0.0);
    }
    let s = normalize(cross(up, e1));
    let t = cross(s, up);
    let p = vec2<f32>(dot(in.world, s), dot(in.world, t)) / u.grid.y;
    // Anti-aliased lines one pixel wide, every 1 and (stronger) every 5.
    let w = fwidth(p);
    let g1 = abs(fract(p - 0.5) - 0.5) / w;
    let line1 = 1.0 - min(min(g1.x, g1.y), 1.0);
    let p5 = p / 5.0;
    let w5 = fwidth(p5);
    let g5 = abs(fract(p5 - 0.5) - 0.5) / w5;
    let line5 = 1.0 - min(min(g5.x, g5.y), 1.0);
    var d = in.world - u.grid_centre.xyz;
    d = d - up * dot(d, up);
    let fade = 1.0 - smoothstep(0.6, 1.0, length(d) / u.grid.x);
    let a = max(line1 * 0.25, line5 * 0.55) * fade;
    return vec4<f32>(vec3<f32>(0.55, 0.58, 0.62), a);
}
