// One invocation: reserves the slots of this frame's emission after the current count, whole
// faucets in order, while they fit in the capacity (a faucet that does not fit pauses this
// frame and is counted); then folds this frame's counts into the 64-bit totals.
// CPU twin: `sources::reserve` (the requests come from `sources::FaucetClock`).

@group(0) @binding(0) var<uniform> E: EmitFrame;
@group(0) @binding(1) var<storage, read_write> state: SimState;
@group(0) @binding(2) var<storage, read> faucets: array<FaucetGpu>;
@group(0) @binding(3) var<storage, read_write> grants: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read> ids: array<u32>;

fn add64(lo: u32, hi: u32, x: u32) -> vec2<u32> {
    let s = lo + x;
    return vec2<u32>(s, hi + select(0u, 1u, s < lo));
}

@compute @workgroup_size(1)
fn emit_reserve() {
    let cap = arrayLength(&ids);
    var base = atomicLoad(&state.count);
    var emitted = 0u;
    var paused = 0u;
    for (var f = 0u; f < E.faucets; f++) {
        let need = faucets[f].layers * faucets[f].lattice_len;
        if need == 0u {
            grants[f] = vec2<u32>(0u, 0u);
        } else if need <= cap - base {
            grants[f] = vec2<u32>(base, 1u);
            base += need;
            emitted += need;
        } else {
            grants[f] = vec2<u32>(0u, 0u);
            paused += 1u;
        }
    }
    atomicStore(&state.count, base);
    let e = add64(state.emitted_lo, state.emitted_hi, emitted);
    state.emitted_lo = e.x;
    state.emitted_hi = e.y;
    let d = add64(state.drained_lo, state.drained_hi, atomicExchange(&state.drained_new, 0u));
    state.drained_lo = d.x;
    state.drained_hi = d.y;
    state.paused = paused;
}
