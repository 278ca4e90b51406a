// The moving bodies and the ground as a virtual fluid at rest density, like the closed domain
// walls (src/sph/walls.rs): without it a particle under a body has half a kernel of
// neighbours, carries no pressure, and the body rests on reflections instead of on the
// water's pressure (weak, jumpy buoyancy). Per particle, the heightmap column under it gives at
// most two surfaces: the ground below and either a body's top below or a body's bottom above.
// Each is taken as the plane through the texel's height with the texel's normal n, at
// distance d = gap |n_y| (gap the vertical gap; steeper texels than MIN_NY and the ground lying
// on a closed domain floor are left to the contact pass and the wall terms).
// - body_density (after density): rho += rho0 prod_walls (1 - Phi_w) (1 - prod_surfaces (1 - Phi(d)))
//   so walls and surfaces together count rho0 (1 - prod (1 - Phi)) as at a domain corner;
// - body_forces (after forces): a += (p rho0 / rho^2) (-dPhi/dd) n per surface, and the body
//   owning the surface receives -m a dt at the surface point x - d n (impulse and angular
//   impulse about its centre of mass, in the contact pass's 64-bit sums).
// CPU twin: `coupling::support`.

@group(0) @binding(0) var<uniform> P: SimParams;
@group(0) @binding(2) var<storage, read> cell_start: array<u32>;
@group(0) @binding(3) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> density: array<f32>;
@group(0) @binding(5) var<storage, read_write> accel: array<vec4<f32>>;
@group(0) @binding(13) var<storage, read_write> state: SimState;

const MIN_NY: f32 = 0.3;

// One supporting surface: unit normal into the water, distance d (m), owner (0: ground).
struct Surface {
    n: vec3<f32>,
    d: f32,
    owner: u32,
}

fn plane(gap: f32, n: vec3<f32>, owner: u32) -> Surface {
    var s = Surface(vec3<f32>(0.0, 1.0, 0.0), BIG, owner);
    let l = length(n);
    if l > 0.0 && abs(n.y) >= MIN_NY * l {
        s.n = n / l;
        s.d = gap * abs(s.n.y);
    }
    return s;
}

// The ground below x (d = BIG when none counts).
fn ground_surface(x: vec3<f32>, t: vec2<i32>) -> Surface {
    let g = textureLoad(ground_s, t, 0);
    let floor_closed = (P.open_mask & 4u) == 0u;
    if g.w < -1.0e29 || x.y < g.w || (floor_closed && g.w <= P.domain_min.y + 1e-3 * P.h) {
        return Surface(vec3<f32>(0.0, 1.0, 0.0), BIG, 0u);
    }
    return plane(x.y - g.w, g.xyz, 0u);
}

// The moving body's top below or bottom above x (d = BIG when none, or when x is inside).
fn body_surface(x: vec3<f32>) -> Surface {
    let m = moving_at(x);
    let owner = m.owner;
    if owner == 0u {
        return Surface(vec3<f32>(0.0, 1.0, 0.0), BIG, 0u);
    }
    let top = m.top;
    let bot = m.bot;
    if x.y > top.w {
        return plane(x.y - top.w, top.xyz, owner);
    }
    if x.y < bot.w {
        return plane(bot.w - x.y, bot.xyz, owner);
    }
    return Surface(vec3<f32>(0.0, 1.0, 0.0), BIG, 0u);
}

fn alive(i: u32) -> bool {
    return i < cell_start[P.num_cells] && pos[i].w == FLAG_ALIVE;
}

@compute @workgroup_size(256)
fn body_density(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if !alive(i) {
        return;
    }
    let x = pos[i].xyz;
    let t = texel_of(x);
    let s0 = ground_surface(x, t);
    let s1 = body_surface(x);
    if s0.d >= P.h && s1.d >= P.h {
        return;
    }
    let inside = (1.0 - wall_density_fraction(s0.d, P.h)) * (1.0 - wall_density_fraction(s1.d, P.h));
    density[i] += P.rest_density * (1.0 - wall_terms(x, P).w) * (1.0 - inside);
}

fn push(s: Surface, x: vec3<f32>, scale: f32) -> vec3<f32> {
    let a = scale * wall_density_slope(s.d, P.h) * s.n;
    if s.owner != 0u && s.d < P.h {
        let j = -P.mass * state.dt * a; // impulse on the body (N s)
        let com = bodies[s.owner - 1u].com.xyz;
        let tq = cross(x - s.d * s.n - com, j);
        let base = (s.owner - 1u) * 12u;
        add64(base + 0u, j.x);
        add64(base + 2u, j.y);
        add64(base + 4u, j.z);
        add64(base + 6u, tq.x);
        add64(base + 8u, tq.y);
        add64(base + 10u, tq.z);
    }
    return a;
}

@compute @workgroup_size(256)
fn body_forces(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = linear_id(wid, nwg, lid);
    if !alive(i) {
        return;
    }
    let x = pos[i].xyz;
    let t = texel_of(x);
    let s0 = ground_surface(x, t);
    let s1 = body_surface(x);
    if s0.d >= P.h && s1.d >= P.h {
        return;
    }
    let rho = density[i];
    let scale = pressure(rho, P) * P.rest_density / (rho * rho);
    let a = accel[i].xyz + push(s0, x, scale) + push(s1, x, scale);
    accel[i] = vec4<f32>(a, 0.0);
    if finite3(a) {
        atomicMax(&state.a_max_bits, bitcast<u32>(length(a)));
    }
}
