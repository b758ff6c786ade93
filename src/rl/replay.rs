//! The replay buffer: a ring of transitions in flat f32 arrays, sampled uniformly.

use rand::RngExt;

/// One transition. `terminal` is set only where the task ended (not at the time limit), so the target
/// bootstraps through truncation.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    pub obs: Vec<f32>,
    pub action: Vec<f32>,
    pub reward: f32,
    pub next_obs: Vec<f32>,
    pub terminal: bool,
}

/// A sampled minibatch, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    pub len: usize,
    pub obs: Vec<f32>,
    pub action: Vec<f32>,
    pub reward: Vec<f32>,
    pub next_obs: Vec<f32>,
    pub terminal: Vec<f32>,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    action_dim: usize,
    obs: Vec<f32>,
    action: Vec<f32>,
    reward: Vec<f32>,
    next_obs: Vec<f32>,
    terminal: Vec<f32>,
    /// Where the next transition goes once the ring is full.
    next: usize,
}

impl ReplayBuffer {
    pub fn new(capacity: usize, obs_dim: usize, action_dim: usize) -> Self {
        Self {
            capacity: capacity.max(1),
            obs_dim,
            action_dim,
            obs: Vec::new(),
            action: Vec::new(),
            reward: Vec::new(),
            next_obs: Vec::new(),
            terminal: Vec::new(),
            next: 0,
        }
    }

    pub fn len(&self) -> usize {
        self.reward.len()
    }

    pub fn is_empty(&self) -> bool {
        self.reward.is_empty()
    }

    /// Adds `t`, overwriting the oldest transition once full. A transition of the wrong shape is refused.
    pub fn push(&mut self, t: &Transition) -> Result<(), String> {
        if t.obs.len() != self.obs_dim
            || t.next_obs.len() != self.obs_dim
            || t.action.len() != self.action_dim
        {
            return Err(format!(
                "transition of {} / {} / {} values for a buffer of observations {} and actions {}",
                t.obs.len(),
                t.action.len(),
                t.next_obs.len(),
                self.obs_dim,
                self.action_dim
            ));
        }
        let terminal = if t.terminal { 1.0 } else { 0.0 };
        if self.len() < self.capacity {
            self.obs.extend(&t.obs);
            self.action.extend(&t.action);
            self.reward.push(t.reward);
            self.next_obs.extend(&t.next_obs);
            self.terminal.push(terminal);
        } else {
            let i = self.next;
            self.obs[i * self.obs_dim..(i + 1) * self.obs_dim].copy_from_slice(&t.obs);
            self.action[i * self.action_dim..(i + 1) * self.action_dim].copy_from_slice(&t.action);
            self.reward[i] = t.reward;
            self.next_obs[i * self.obs_dim..(i + 1) * self.obs_dim].copy_from_slice(&t.next_obs);
            self.terminal[i] = terminal;
            self.next = (i + 1) % self.capacity;
        }
        Ok(())
    }

    /// `size` transitions drawn uniformly with replacement; `None` while empty.
    pub fn sample(&self, size: usize, rng: &mut impl rand::Rng) -> Option<Batch> {
        if self.is_empty() {
            return None;
        }
        let mut batch = Batch {
            len: size,
            obs: Vec::with_capacity(size * self.obs_dim),
            action: Vec::with_capacity(size * self.action_dim),
            reward: Vec::with_capacity(size),
            next_obs: Vec::with_capacity(size * self.obs_dim),
            terminal: Vec::with_capacity(size),
        };
        for _ in 0..size {
            let i = rng.random_range(0..self.len());
            batch
                .obs
                .extend(&self.obs[i * self.obs_dim..(i + 1) * self.obs_dim]);
            batch
                .action
                .extend(&self.action[i * self.action_dim..(i + 1) * self.action_dim]);
            batch.reward.push(self.reward[i]);
            batch
                .next_obs
                .extend(&self.next_obs[i * self.obs_dim..(i + 1) * self.obs_dim]);
            batch.terminal.push(self.terminal[i]);
        }
        Some(batch)
    }

    /// The buffer as little-endian bytes: a header of five u64 (capacity, observation and action sizes, length,
    /// next slot), then the arrays.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        for v in [
            self.capacity,
            self.obs_dim,
            self.action_dim,
            self.len(),
            self.next,
        ] {
            out.extend((v as u64).to_le_bytes());
        }
        for array in [
            &self.obs,
            &self.action,
            &self.reward,
            &self.next_obs,
            &self.terminal,
        ] {
            for v in array.iter() {
                out.extend(v.to_le_bytes());
            }
        }
        out
    }

    /// Reads [`to_bytes`](Self::to_bytes)' format; a truncated or inconsistent file is an error.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, String> {
        let word = |k: usize| -> Result<usize, String> {
            let b = bytes.get(8 * k..8 * k + 8).ok_or("truncated header")?;
            Ok(u64::from_le_bytes(b.try_into().map_err(|_| "truncated header")?) as usize)
        };
        let (capacity, obs_dim, action_dim, len, next) =
            (word(0)?, word(1)?, word(2)?, word(3)?, word(4)?);
        if len > capacity || next >= capacity.max(1) {
            return Err(format!(
                "length {len} and next slot {next} do not fit a capacity of {capacity}"
            ));
        }
        let sizes = [len * obs_dim, len * action_dim, len, len * obs_dim, len];
        let expected = 40 + 4 * sizes.iter().sum::<usize>();
        if bytes.len() != expected {
            return Err(format!(
                "{} bytes where the header implies {expected}",
                bytes.len()
            ));
        }
        let mut at = 40;
        let mut take = |n: usize| -> Vec<f32> {
            let v = bytes[at..at + 4 * n]
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            at += 4 * n;
            v
        };
        Ok(Self {
            capacity,
            obs_dim,
            action_dim,
            obs: take(sizes[0]),
            action: take(sizes[1]),
            reward: take(sizes[2]),
            next_obs: take(sizes[3]),
            terminal: take(sizes[4]),
            next,
        })
    }
}
