// RG-VLMD Studio scene shader: instanced shaded primitives (spheres, cylinders, boxes) and a
// ground grid, lit by a soft key light and a sky/ground hemisphere.

struct Camera {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    // xyz: direction towards the key light; w: grid cell size in world units.
    light: vec4<f32>,
    // x: grid half extent; y: ground height.
    ground: vec4<f32>,
};

@group(0) @binding(0) var<uniform> camera: Camera;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
};

struct InstanceIn {
    @location(2) model_0: vec4<f32>,
    @location(3) model_1: vec4<f32>,
    @location(4) model_2: vec4<f32>,
    @location(5) model_3: vec4<f32>,
    @location(6) normal_0: vec3<f32>,
    @location(7) normal_1: vec3<f32>,
    @location(8) normal_2: vec3<f32>,
    @location(9) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn, i: InstanceIn) -> VertexOut {
    let model = mat4x4<f32>(i.model_0, i.model_1, i.model_2, i.model_3);
    let normal_matrix = mat3x3<f32>(i.normal_0, i.normal_1, i.normal_2);
    let world = model * vec4<f32>(v.position, 1.0);
    var out: VertexOut;
    out.clip = camera.view_proj * world;
    out.world = world.xyz;
    out.normal = normalize(normal_matrix * v.normal);
    out.color = i.color;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    let l = normalize(camera.light.xyz);
    let v = normalize(camera.eye.xyz - in.world);
    let h = normalize(l + v);
    let sky = vec3<f32>(0.80, 0.85, 0.95);
    let earth = vec3<f32>(0.35, 0.32, 0.30);
    let hemisphere = mix(earth, sky, 0.5 + 0.5 * n.y);
    let diffuse = max(dot(n, l), 0.0);
    let specular = pow(max(dot(n, h), 0.0), 32.0) * 0.25;
    let base = in.color.rgb;
    let lit = base * (0.45 * hemisphere + 0.65 * diffuse) + vec3<f32>(specular);
    return vec4<f32>(lit, 1.0);
}

struct GridOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
};

@vertex
fn vs_grid(@builtin(vertex_index) index: u32) -> GridOut {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let c = corners[index] * camera.ground.x;
    let world = vec3<f32>(c.x + camera.ground.z, camera.ground.y, c.y + camera.ground.w);
    var out: GridOut;
    out.clip = camera.view_proj * vec4<f32>(world, 1.0);
    out.world = world;
    return out;
}

@fragment
fn fs_grid(in: GridOut) -> @location(0) vec4<f32> {
    let cell = camera.light.w;
    let p = in.world.xz / cell;
    let width = fwidth(p);
    let line = abs(fract(p - 0.5) - 0.5) / width;
    let strength = 1.0 - min(min(line.x, line.y), 1.0);
    let center = vec2<f32>(camera.ground.z, camera.ground.w);
    let fade = 1.0 - smoothstep(0.4, 1.0, length(in.world.xz - center) / camera.ground.x);
    let floor = vec3<f32>(0.86, 0.87, 0.89);
    let ink = vec3<f32>(0.62, 0.64, 0.68);
    let background = vec3<f32>(0.93, 0.94, 0.96);
    let color = mix(floor, ink, strength * 0.8);
    return vec4<f32>(mix(background, color, fade), 1.0);
}
