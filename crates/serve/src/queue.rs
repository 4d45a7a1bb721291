//! The bounded job queue: at most `capacity` jobs admitted (running or waiting), at most `workers`
//! running at once on tokio's blocking thread pool. A job that finds the queue full is refused at once
//! (503 with `Retry-After`), so memory stays bounded however many clients come. Request bodies are
//! read before a job is admitted (a slow upload holds no place in the queue), at most
//! [`UPLOADS_PER_PLACE`] per place at once, so the bodies in memory are bounded too.

use crate::ApiError;
use std::sync::Arc;
use tokio::sync::{OwnedSemaphorePermit, Semaphore};

/// Request bodies read at once per place in the queue.
pub const UPLOADS_PER_PLACE: usize = 4;

#[derive(Clone)]
pub struct Queue {
    admitted: Arc<Semaphore>,
    uploads: Arc<Semaphore>,
    workers: Arc<Semaphore>,
    capacity: usize,
    retry_after_s: u32,
}

/// A place in the queue, held until the job (or stream) ends.
pub struct Ticket {
    _permit: OwnedSemaphorePermit,
}

impl Queue {
    /// `capacity` ≥ 1 admitted jobs, `workers` ≥ 1 running; refused clients are told to retry after
    /// `retry_after_s` seconds.
    pub fn new(capacity: usize, workers: usize, retry_after_s: u32) -> Self {
        Self {
            admitted: Arc::new(Semaphore::new(capacity.max(1))),
            uploads: Arc::new(Semaphore::new(capacity.max(1) * UPLOADS_PER_PLACE)),
            workers: Arc::new(Semaphore::new(workers.max(1))),
            capacity: capacity.max(1),
            retry_after_s,
        }
    }

    /// A place in the queue, or 503 when it is full.
    pub fn admit(&self) -> Result<Ticket, ApiError> {
        let permit =
            self.admitted.clone().try_acquire_owned().map_err(|_| ApiError::busy(self.retry_after_s))?;
        Ok(Ticket { _permit: permit })
    }

    /// A body being read, or 503 when [`UPLOADS_PER_PLACE`] per place are being read already.
    pub fn upload(&self) -> Result<Ticket, ApiError> {
        let permit = self.uploads.clone().try_acquire_owned().map_err(|_| ApiError {
            message: "too many uploads at once; retry later".into(),
            ..ApiError::busy(self.retry_after_s)
        })?;
        Ok(Ticket { _permit: permit })
    }

    /// Jobs admitted now (running or waiting).
    pub fn depth(&self) -> usize {
        self.capacity - self.admitted.available_permits()
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Runs `job` on the blocking pool once a worker is free; the ticket is held until it ends.
    pub async fn run<T: Send + 'static>(
        &self,
        ticket: Ticket,
        job: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T, ApiError> {
        let worker = self.worker().await?;
        let done = tokio::task::spawn_blocking(move || {
            let _held = (ticket, worker);
            job()
        });
        done.await.map_err(|e| ApiError::internal(format!("the generation failed: {e}")))
    }

    /// A running slot, waited for; for streams, which run window by window.
    pub async fn worker(&self) -> Result<OwnedSemaphorePermit, ApiError> {
        self.workers.clone().acquire_owned().await.map_err(|_| ApiError::internal("the queue is closed"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn refuses_beyond_capacity_and_frees_places() {
        let q = Queue::new(2, 1, 3);
        let (a, b) = (q.admit().unwrap(), q.admit().unwrap());
        assert_eq!(q.depth(), 2);
        let refused = q.admit().err().unwrap();
        assert_eq!(refused.status, axum::http::StatusCode::SERVICE_UNAVAILABLE);
        assert_eq!(refused.retry_after_s, Some(3));
        assert_eq!(q.run(a, || 7).await.unwrap(), 7);
        assert_eq!(q.depth(), 1);
        drop(b);
        assert_eq!(q.depth(), 0);
    }

    #[test]
    fn bounds_the_uploads_apart_from_the_jobs() {
        let q = Queue::new(1, 1, 2);
        let uploads: Vec<_> = (0..UPLOADS_PER_PLACE).map(|_| q.upload().unwrap()).collect();
        let refused = q.upload().err().unwrap();
        assert_eq!(refused.status, axum::http::StatusCode::SERVICE_UNAVAILABLE);
        assert!(refused.message.contains("uploads"), "{}", refused.message);
        assert!(q.admit().is_ok(), "uploads hold no place in the queue");
        drop(uploads);
        assert!(q.upload().is_ok());
    }
}
