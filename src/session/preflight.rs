//! The bounded pool that preflights (dry runs) run on, so that a flood of them cannot take the
//! CPU the control loops need (docs/architecture.md, "Threads").
//!
//! A preflight is CPU work (tens of milliseconds for the longest move). At most `workers` run
//! at once, on tokio's blocking threads, and at most `queue` more wait for a place; beyond that
//! a submission is refused at once with [`SessionError::PreflightBusy`], which tells the client
//! when to try again. The default leaves one core to the control loops.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use tokio::sync::Semaphore;

use super::error::SessionError;

/// Preflights that may wait for a place, per worker, before more are refused.
pub const QUEUE_PER_WORKER: usize = 8;
/// What a refused client is told to wait before it tries again.
pub const RETRY_AFTER: Duration = Duration::from_secs(1);

/// A bounded pool of preflight workers, shared by every session of a server.
#[derive(Debug)]
pub struct PreflightPool {
    places: Semaphore,
    workers: usize,
    /// Waiting or running.
    admitted: AtomicUsize,
    /// Most waiting or running at once.
    capacity: usize,
}

impl PreflightPool {
    /// A pool of `workers` (at least 1) places and `queue` more waiting.
    pub fn new(workers: usize, queue: usize) -> Self {
        let workers = workers.max(1);
        Self {
            places: Semaphore::new(workers),
            workers,
            admitted: AtomicUsize::new(0),
            capacity: workers + queue,
        }
    }

    /// One worker for every core but one (at least one), each with [`QUEUE_PER_WORKER`] waiting.
    pub fn for_this_machine() -> Arc<Self> {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let workers = cores.saturating_sub(1).max(1);
        Arc::new(Self::new(workers, workers * QUEUE_PER_WORKER))
    }

    /// How many preflights run at once at most.
    pub fn workers(&self) -> usize {
        self.workers
    }

    /// Preflights running or waiting now.
    pub fn admitted(&self) -> usize {
        self.admitted.load(Ordering::Acquire)
    }

    /// Runs `work` on a blocking thread once a place is free, or refuses at once when the
    /// queue is full.
    pub async fn run<T: Send + 'static>(
        &self,
        work: impl FnOnce() -> Result<T, SessionError> + Send + 'static,
    ) -> Result<T, SessionError> {
        let admitted = self.admitted.fetch_add(1, Ordering::AcqRel);
        let _slot = Slot(&self.admitted);
        if admitted >= self.capacity {
            return Err(SessionError::PreflightBusy { retry_after: RETRY_AFTER, running: self.workers });
        }
        let _place = self.places.acquire().await.map_err(|_| SessionError::ShutDown)?;
        tokio::task::spawn_blocking(work).await.map_err(|_| SessionError::ShutDown)?
    }
}

/// Gives the admission back however the future ends (done, refused, or dropped by a client
/// that left while waiting).
struct Slot<'a>(&'a AtomicUsize);

impl Drop for Slot<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::AcqRel);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_full_pool_refuses_at_once_and_frees_its_places() {
        let pool = Arc::new(PreflightPool::new(1, 1));
        let (release, held) = std::sync::mpsc::channel::<()>();
        let (started_tx, started) = tokio::sync::oneshot::channel();
        let running = tokio::spawn({
            let pool = pool.clone();
            async move {
                pool.run(move || {
                    let _ = started_tx.send(());
                    let _ = held.recv();
                    Ok(1)
                })
                .await
            }
        });
        started.await.unwrap();
        // One runs; the next waits; the one after is refused.
        let waiting = tokio::spawn({
            let pool = pool.clone();
            async move { pool.run(|| Ok(2)).await }
        });
        tokio::task::yield_now().await;
        while pool.admitted.load(Ordering::Acquire) < 2 {
            tokio::task::yield_now().await;
        }
        let refused = pool.run(|| Ok(3)).await;
        assert!(matches!(refused, Err(SessionError::PreflightBusy { running: 1, .. })), "{refused:?}");
        release.send(()).unwrap();
        assert_eq!(running.await.unwrap(), Ok(1));
        assert_eq!(waiting.await.unwrap(), Ok(2));
        assert_eq!(pool.admitted.load(Ordering::Acquire), 0);
        assert_eq!(pool.run(|| Ok(4)).await, Ok(4));
    }
}
