//! Compact ids for the bodies the water sees, reused once their bodies are gone.

use foldhash::HashMap;
use rapier3d::prelude::{RigidBodyHandle, RigidBodySet};

/// Compact ids of the bodies the water sees; texel owners are id + 1. An id is kept for its
/// body's life; a removed body's id draws nothing and gets a zero [`super::BodyGpu`] until it is
/// handed to another body ([`BodyTable::release_gone`]), so a game that spawns and removes
/// bodies (debris, projectiles) keeps as many ids, GPU body slots and read-back bytes as it
/// has bodies at once, not as it ever had.
#[derive(Debug, Clone, Default)]
pub struct BodyTable {
    /// The body of each id; `RigidBodyHandle::invalid()` for an id whose body is gone.
    handles: Vec<RigidBodyHandle>,
    index: HashMap<RigidBodyHandle, u32>,
    /// Ids of bodies found gone, with the frame they were found in: free once a frame from
    /// then on has cleared the GPU's impulse sums ([`BodyTable::sums_cleared`]).
    gone: Vec<(u32, u64)>,
    /// Ids free for another body.
    free: Vec<u32>,
    /// Ids handed from `free` to new bodies since [`BodyTable::take_reused`]: their GPU state
    /// that lasts from frame to frame (the water's shares) must start over.
    reused: Vec<u32>,
    /// The frame each id was last asked for ([`BodyTable::id`]), and the frame now.
    seen: Vec<u64>,
    frame: u64,
}

impl BodyTable {
    /// Starts frame `frame`: the ids asked for from now on count as seen in it.
    pub fn begin(&mut self, frame: u64) {
        self.frame = frame;
    }

    /// Id of `h`, adding it if new (with a free id if there is one).
    pub fn id(&mut self, h: RigidBodyHandle) -> u32 {
        let i = match self.index.get(&h) {
            Some(&i) => i,
            None => {
                let i = match self.free.pop() {
                    Some(i) => {
                        self.handles[i as usize] = h;
                        self.reused.push(i);
                        i
                    }
                    None => {
                        self.handles.push(h);
                        self.seen.push(0);
                        self.handles.len() as u32 - 1
                    }
                };
                self.index.insert(h, i);
                i
            }
        };
        self.seen[i as usize] = self.frame;
        i
    }

    /// Takes back the ids not asked for this frame whose bodies are no longer in `bodies`.
    /// They are handed out again once [`BodyTable::sums_cleared`] says a frame from this one
    /// on cleared the GPU's impulse sums, which may still hold the old body's (the sums keep
    /// accumulating on the GPU while the read-back ring is full).
    pub fn release_gone(&mut self, bodies: &RigidBodySet) {
        for (i, h) in self.handles.iter_mut().enumerate() {
            if self.seen[i] != self.frame
                && *h != RigidBodyHandle::invalid()
                && !bodies.contains(*h)
            {
                self.index.remove(h);
                *h = RigidBodyHandle::invalid();
                self.gone.push((i as u32, self.frame));
            }
        }
    }

    /// The ids handed to new bodies since the last call that another body had before.
    pub fn take_reused(&mut self) -> Vec<u32> {
        std::mem::take(&mut self.reused)
    }

    /// The GPU's impulse sums were copied out and cleared in frame `frame`: the ids found gone
    /// by then hold nothing of their old bodies any more, and are free.
    pub fn sums_cleared(&mut self, frame: u64) {
        let free = &mut self.free;
        self.gone.retain(|&(i, found)| {
            let clean = found <= frame;
            if clean {
                free.push(i);
            }
            !clean
        });
    }

    /// Id of `h` if present.
    pub fn get(&self, h: RigidBodyHandle) -> Option<u32> {
        self.index.get(&h).copied()
    }

    /// Body of each id.
    pub fn handles(&self) -> &[RigidBodyHandle] {
        &self.handles
    }

    /// Ids handed out.
    pub fn len(&self) -> usize {
        self.handles.len()
    }

    /// True when no body has an id.
    pub fn is_empty(&self) -> bool {
        self.handles.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    /// An id comes back only after its body is gone from the set and not asked for, and is
    /// handed out again only after a frame from then on cleared the sums, and reported then;
    /// live bodies keep theirs. Random removals and additions over frames, against a model of the rule.
    #[test]
    fn ids_of_bodies_gone_are_reused_after_the_sums_clear() {
        let mut r = rand::rng();
        let mut bodies = RigidBodySet::new();
        let mut t = BodyTable::default();
        let mut live: Vec<RigidBodyHandle> = Vec::new();
        let mut ids = HashMap::default();
        let (mut most, mut made) = (0, 0);
        let (mut islands, mut colliders) = (
            rapier3d::prelude::IslandManager::new(),
            rapier3d::prelude::ColliderSet::new(),
        );
        let (mut joints, mut multibody) = (
            rapier3d::prelude::ImpulseJointSet::new(),
            rapier3d::prelude::MultibodyJointSet::new(),
        );
        for frame in 0..300u64 {
            for _ in 0..r.random_range(0..3) {
                live.push(bodies.insert(rapier3d::prelude::RigidBodyBuilder::dynamic()));
                made += 1;
            }
            while live.len() > 12 || (!live.is_empty() && r.random_bool(0.5)) {
                let h = live.swap_remove(r.random_range(0..live.len()));
                bodies.remove(
                    h,
                    &mut islands,
                    &mut colliders,
                    &mut joints,
                    &mut multibody,
                    true,
                );
            }
            t.begin(frame);
            let free_before = t.free.clone();
            let mut handed = Vec::new();
            for &h in &live {
                let i = t.id(h);
                if !ids.contains_key(&h) && free_before.contains(&i) {
                    handed.push(i);
                }
                // A live body keeps its id, and no two live bodies share one.
                assert_eq!(*ids.entry(h).or_insert(i), i, "frame {frame}");
            }
            // The ids another body had are reported once, for their shares to start over.
            let mut reused = t.take_reused();
            reused.sort_unstable();
            handed.sort_unstable();
            assert_eq!(reused, handed, "frame {frame}");
            t.release_gone(&bodies);
            let mut taken: Vec<u32> = live.iter().map(|h| ids[h]).collect();
            taken.sort_unstable();
            taken.dedup();
            assert_eq!(taken.len(), live.len(), "frame {frame}: an id shared");
            // Every id is a live body's, gone (waiting for the sums) or free.
            assert_eq!(
                t.len(),
                live.len() + t.gone.len() + t.free.len(),
                "frame {frame}"
            );
            most = most.max(live.len() + t.gone.len());
            if r.random_bool(0.7) {
                t.sums_cleared(frame);
                assert!(t.gone.is_empty());
            }
            ids.retain(|h, _| live.contains(h));
        }
        // Ids stay as many as the most bodies alive or waiting at once, not as ever made.
        assert!(
            t.len() <= most,
            "{} ids, at most {most} alive or waiting",
            t.len()
        );
        assert!(t.len() * 4 < made, "{} ids for {made} bodies made", t.len());
    }
}
