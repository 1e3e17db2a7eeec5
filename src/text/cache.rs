//! Embeddings cached per distinct text (the encoders are frozen, so an embedding never changes).
use super::TextEncoder;
use std::collections::HashMap;
use std::sync::Mutex;
use tch::Tensor;

/// Wraps an encoder and remembers each text's embedding; only unseen texts reach the encoder.
pub struct CachedEncoder {
    inner: Box<dyn TextEncoder>,
    cache: Mutex<HashMap<String, Tensor>>,
}

impl CachedEncoder {
    /// Wraps `inner`.
    pub fn new(inner: Box<dyn TextEncoder>) -> Self {
        CachedEncoder {
            inner,
            cache: Mutex::new(HashMap::new()),
        }
    }

    /// Number of distinct texts embedded so far.
    pub fn len(&self) -> usize {
        self.cache.lock().unwrap().len()
    }

    /// Forgets every cached embedding (long-running services bound the cache with it).
    pub fn clear(&self) {
        self.cache.lock().unwrap().clear();
    }

    /// Embeds every text of `texts` that is not cached yet (one encoder forward per text, see
    /// `encode`), reporting `on_chunk(done, total)` every `chunk` texts. Training calls
    /// this once over the corpus' captions so that no step pays for the encoder (a cold batch of
    /// 64 MiniLM captions costs about as much as a `small` training step). Returns how many texts
    /// were embedded.
    pub fn warm(
        &self,
        texts: &[&str],
        chunk: usize,
        mut on_chunk: impl FnMut(usize, usize),
    ) -> anyhow::Result<usize> {
        let mut todo: Vec<&str> = {
            let cache = self.cache.lock().unwrap();
            texts
                .iter()
                .copied()
                .filter(|t| !cache.contains_key(*t))
                .collect()
        };
        todo.sort_unstable_by(|a, b| a.len().cmp(&b.len()).then(a.cmp(b)));
        todo.dedup();
        let total = todo.len();
        for (i, part) in todo.chunks(chunk.max(1)).enumerate() {
            let _ = self.encode(part)?;
            on_chunk((i * chunk.max(1) + part.len()).min(total), total);
        }
        Ok(total)
    }

    /// True before the first text.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl TextEncoder for CachedEncoder {
    fn encode(&self, texts: &[&str]) -> anyhow::Result<Tensor> {
        let mut cache = self.cache.lock().unwrap();
        let mut missing: Vec<&str> = Vec::new();
        for t in texts {
            if !cache.contains_key(*t) && !missing.contains(t) {
                missing.push(t);
            }
        }
        // One text per forward: a padded batch changes the float result in the last bits, and
        // an embedding must not depend on which texts it happened to be batched with (exact
        // `--resume`, reproducible runs).
        for t in missing {
            let e = tch::no_grad(|| self.inner.encode(&[t]))?;
            cache.insert(t.to_string(), e.get(0));
        }
        let rows: Vec<Tensor> = texts.iter().map(|t| cache[*t].shallow_clone()).collect();
        Ok(Tensor::stack(&rows, 0))
    }
    fn dim(&self) -> i64 {
        self.inner.dim()
    }
    fn name(&self) -> &str {
        self.inner.name()
    }
}
