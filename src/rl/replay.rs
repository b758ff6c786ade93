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
}
