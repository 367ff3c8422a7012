//! Checkpoints: the whole state of a run, so a resumed run is bit-identical to an uninterrupted one.
//!
//! What a later step depends on, and so what a checkpoint holds: the step counter and time; every
//! particle's position, velocity, spin, force and torque (the forces of the last evaluation drive
//! the next opening half kick); removed, stuck and frozen particles with their wall offsets; the
//! contact history of every touching pair and wall contact (tangential, rolling and twisting
//! springs); the bonds with their springs; the hard-sphere impact counters. Walls move as functions
//! of time, so the time fixes their phases. The scene's random numbers are all drawn while the
//! scene is built, from its seed, so no generator state is needed. The neighbour list is rebuilt on
//! resume: which pairs it lists beyond the touching ones, and when it is rebuilt, changes no
//! force, so no result depends on it.
//!
//! Format: the magic `DEMCKPT1`, a little-endian body, and an FNV-1a checksum of the body. The body
//! starts with a hash of the scene text, so a checkpoint is only resumed with the scene it came
//! from. [`write_atomic`] writes a temporary file, fsyncs it, renames it over the old checkpoint and
//! fsyncs the directory: a checkpoint on disk is always complete.

use crate::contact::HistoryRecord;
use crate::sim::Stuck;
use crate::state::V3;
use crate::Simulation;
use std::io::Write;
use std::path::Path;

const MAGIC: &[u8; 8] = b"DEMCKPT1";

/// What a checkpoint records of its scene's text, to refuse another scene's.
pub fn scene_digest(text: &str) -> u64 {
    fnv1a(text.as_bytes())
}

/// FNV-1a, 64 bits.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Little-endian encoder.
#[derive(Default)]
pub(crate) struct Enc(pub Vec<u8>);

impl Enc {
    pub fn u64(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    pub fn f64(&mut self, x: f64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    pub fn v3(&mut self, x: &V3) {
        for k in 0..3 {
            self.f64(x[k]);
        }
    }
    pub fn flag(&mut self, b: bool) {
        self.0.push(b as u8);
    }
}

/// Little-endian decoder; every read checks the length.
pub(crate) struct Dec<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Dec<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len()).ok_or("the checkpoint is truncated")?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    pub fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().map_err(|_| "bad length")?))
    }
    pub fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_bits(self.u64()?))
    }
    pub fn v3(&mut self) -> Result<V3, String> {
        Ok(V3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    pub fn flag(&mut self) -> Result<bool, String> {
        Ok(self.take(1)?[0] != 0)
    }
    /// A count, checked against what the remaining bytes could hold.
    pub fn count(&mut self, bytes_each: usize) -> Result<usize, String> {
        let n = self.u64()? as usize;
        if n.saturating_mul(bytes_each.max(1)) > self.b.len() - self.at {
            return Err(format!("the checkpoint claims {n} records, more than it holds"));
        }
        Ok(n)
    }
}

impl Simulation {
    /// The run's state as checkpoint bytes (see the module docs).
    pub fn checkpoint(&self, scene_text: &str) -> Vec<u8> {
        self.checkpoint_of(scene_digest(scene_text))
    }

    /// [`Simulation::checkpoint`] for the scene text whose [`scene_digest`] is `digest`, so that
    /// a run need not keep the text.
    pub fn checkpoint_of(&self, digest: u64) -> Vec<u8> {
        let mut e = Enc::default();
        e.u64(digest);
        e.u64(self.step_count);
        e.f64(self.time);
        e.f64(self.dt);
        let p = &self.particles;
        e.u64(p.len() as u64);
        for i in 0..p.len() {
            for x in [&p.pos[i], &p.vel[i], &p.omega[i], &p.force[i], &p.torque[i]] {
                e.v3(x);
            }
            e.flag(p.removed[i]);
            e.flag(self.frozen[i]);
            match Stuck::of(&self.stuck, i) {
                Some(s) => {
                    e.flag(true);
                    e.u64(s.wall as u64);
                    e.v3(&s.local);
                }
                None => e.flag(false),
            }
        }
        e.u64(self.stuck_list.len() as u64);
        for &i in &self.stuck_list {
            e.u64(i as u64);
        }
        let hist = self.save_history();
        e.u64(hist.len() as u64);
        for r in &hist {
            e.u64(r.i as u64);
            e.u64(r.j as u64);
            e.flag(r.wall);
            e.flag(r.touching);
            e.u64(r.values.len() as u64);
            for &v in &r.values {
                e.f64(v);
            }
        }
        let counts = self.hard_counts().unwrap_or_default();
        for c in [counts.pair, counts.wall, counts.collapsed, counts.resyncs] {
            e.u64(c);
        }
        match self.extra.as_ref().and_then(|x| x.bonds.as_ref()) {
            Some(b) => {
                e.flag(true);
                b.encode(&mut e);
            }
            None => e.flag(false),
        }
        // the numbering of the last renumbering (an optional trailing field: checkpoints
        // written before it existed end here)
        if let Some(order) = &self.order {
            e.flag(true);
            e.u64(order.len() as u64);
            for &k in order {
                e.u64(k as u64);
            }
        }
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&e.0);
        out.extend_from_slice(&fnv1a(&e.0).to_le_bytes());
        out
    }

    /// Restores a checkpoint written by [`Simulation::checkpoint`] for the same scene text.
    pub fn restore(&mut self, bytes: &[u8], scene_text: &str) -> Result<(), String> {
        if bytes.len() < 16 || &bytes[..8] != MAGIC {
            return Err("not a checkpoint of this engine (bad magic number)".into());
        }
        let body = &bytes[8..bytes.len() - 8];
        let sum = u64::from_le_bytes(bytes[bytes.len() - 8..].try_into().map_err(|_| "bad length")?);
        if fnv1a(body) != sum {
            return Err("the checkpoint is damaged (checksum mismatch)".into());
        }
        let mut d = Dec { b: body, at: 0 };
        if d.u64()? != scene_digest(scene_text) {
            return Err("the checkpoint was written for another scene (or the scene file changed since); resume with the scene it came from".into());
        }
        let step = d.u64()?;
        let time = d.f64()?;
        let dt = d.f64()?;
        if dt.to_bits() != self.dt.to_bits() {
            return Err(format!("the checkpoint's time step {dt:e} s differs from the scene's {:e} s", self.dt));
        }
        let n = d.count(5 * 24 + 3)?;
        if n != self.particles.len() {
            return Err(format!("the checkpoint holds {n} particles, the scene {}", self.particles.len()));
        }
        let nw = self.walls.len();
        self.stuck.clear();
        for i in 0..n {
            let p = &mut self.particles;
            p.pos[i] = d.v3()?;
            p.vel[i] = d.v3()?;
            p.omega[i] = d.v3()?;
            p.force[i] = d.v3()?;
            p.torque[i] = d.v3()?;
            p.removed[i] = d.flag()?;
            self.frozen[i] = d.flag()?;
            if d.flag()? {
                let wall = d.u64()? as usize;
                if wall >= nw {
                    return Err(format!("particle {i} is stuck to wall {wall}, but the scene has {nw} walls"));
                }
                Stuck::put(&mut self.stuck, n, i, Stuck { wall, local: d.v3()? });
            }
        }
        let ns = d.count(8)?;
        self.stuck_list = (0..ns).map(|_| d.u64().map(|i| i as usize)).collect::<Result<_, _>>()?;
        if self.stuck_list.iter().any(|&i| i >= n) {
            return Err("a stuck particle index is out of range".into());
        }
        let nh = d.count(26)?;
        let mut hist = Vec::with_capacity(nh);
        for _ in 0..nh {
            let (i, j, wall, touching) = (d.u64()? as u32, d.u64()? as u32, d.flag()?, d.flag()?);
            let k = d.count(8)?;
            let values = (0..k).map(|_| d.f64()).collect::<Result<_, _>>()?;
            hist.push(HistoryRecord { i, j, wall, touching, values });
        }
        let counts = [d.u64()?, d.u64()?, d.u64()?, d.u64()?];
        let has_bonds = d.flag()?;
        match (has_bonds, self.extra.as_mut().and_then(|x| x.bonds.as_mut())) {
            (true, Some(b)) => b.decode(&mut d, n)?,
            (false, None) => {}
            _ => return Err("the checkpoint and the scene disagree about bonds".into()),
        }
        let mut order = None;
        if d.at < body.len() && d.flag()? {
            let k = d.count(8)?;
            let v: Vec<u32> = (0..k).map(|_| d.u64().map(|x| x as u32)).collect::<Result<_, _>>()?;
            let mut seen = vec![false; n];
            if k != n || v.iter().any(|&x| (x as usize) >= n || std::mem::replace(&mut seen[x as usize], true)) {
                return Err("the checkpoint's particle order is not a permutation of its particles".into());
            }
            order = Some(v);
        }
        if d.at != body.len() {
            return Err("the checkpoint has trailing data".into());
        }
        self.order = order;
        self.step_count = step;
        self.time = time;
        if let Some(ins) = self.inserter.as_mut() {
            ins.resume_at((step as f64 - 0.5) * dt); // the batches before the resumed step's boundary have run
        }
        self.set_hard_counts(counts);
        self.resume_with_history(&hist);
        Ok(())
    }
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, fsync, rename, fsync of the
/// directory.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let tmp = path.with_extension("ckpt.tmp");
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)?;
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all(); // some file systems refuse fsync on a directory; the rename stands
    }
    Ok(())
}
