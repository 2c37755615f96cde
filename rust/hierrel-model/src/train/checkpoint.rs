//! The run's files on disk: the sampling model, snapshots, and the checkpoint written
//! to `checkpoint.new/` and swapped in by renames (a kill at any moment leaves one
//! complete checkpoint).

use super::*;

impl Trainer {
    /// Saves the sampling model (the EMA when kept, else the training weights) as a
    /// model folder `dir` (float16 with `half`).
    fn save_sampling_model(&mut self, dir: &Path, half: bool) -> Result<(), ModelError> {
        self.model.card.step = self.step;
        self.model.card.training = self.config_text.clone();
        // The model saves its own variables (and creates the folder), so the EMA is
        // swapped in for the save.
        self.with_sampling_weights(|m| m.save(dir, half))
    }

    /// Keeps a float16 copy of the sampling model in `snapshots/step-NNNNNNN/`.
    pub fn snapshot(&mut self) -> Result<PathBuf, ModelError> {
        let dir = self.dir.join(SNAPSHOT_DIR).join(format!("step-{:07}", self.step));
        self.save_sampling_model(&dir, true)?;
        Ok(dir)
    }

    /// Writes the checkpoint (weights, card, optimizer state) and swaps it in.
    pub fn checkpoint(&mut self) -> Result<(), ModelError> {
        let new = self.dir.join("checkpoint.new");
        if new.exists() {
            std::fs::remove_dir_all(&new).map_err(io(&new))?;
        }
        let compact = self.cfg.train.compact_checkpoints;
        self.save_sampling_model(&new, compact)?;
        if !self.ema.is_empty() || compact {
            // The model file holds the EMA or float16 weights; the training weights go
            // beside it (float32).
            let named: Vec<(String, Tensor)> = self
                .adam
                .names
                .iter()
                .cloned()
                .zip(self.adam.params.iter().map(|t| t.detach().to_device(Device::Cpu)))
                .collect();
            Tensor::write_safetensors(&named, new.join(TRAINING_WEIGHTS_FILE))?;
        }
        self.adam.save(&new.join(OPTIMIZER_FILE), compact)?;
        let cur = self.dir.join("checkpoint");
        let old = self.dir.join("checkpoint.old");
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(io(&old))?;
        }
        if cur.exists() {
            std::fs::rename(&cur, &old).map_err(io(&cur))?;
        }
        std::fs::rename(&new, &cur).map_err(io(&new))?;
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(io(&old))?;
        }
        Ok(())
    }
}
