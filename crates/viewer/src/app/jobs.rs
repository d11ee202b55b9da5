//! The one background-job type of the app: every long task (motion prediction, the FEM
//! force-extension sweep, the stress overlay, reach envelopes) runs as a [`Job`] on a worker
//! thread while the UI keeps drawing frames.
//!
//! A job has a progress value that the worker reports ([`JobContext::report`]) and the UI
//! reads each frame ([`Job::progress`]), a cancel flag that the worker polls
//! ([`JobContext::cancelled`]), and, once the worker returns, its result or its error
//! ([`Job::poll`], [`Job::take_finished`]). Dropping a job cancels it: the worker stops at its
//! next check of the flag and its result is dropped. A computation without such a check runs
//! to its end, unseen.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

/// What a job and its worker share.
#[derive(Debug)]
struct Shared<P> {
    cancelled: AtomicBool,
    progress: Mutex<Option<P>>,
}

/// The worker's side of a job: its cancel flag and where it reports progress.
#[derive(Debug)]
pub struct JobContext<P> {
    shared: Arc<Shared<P>>,
}

impl<P> JobContext<P> {
    /// Whether the job was cancelled or dropped: the worker should stop (its result is
    /// dropped anyway).
    pub fn cancelled(&self) -> bool {
        self.shared.cancelled.load(Ordering::Relaxed)
    }

    /// Reports progress: [`Job::progress`] returns the latest report.
    pub fn report(&self, progress: P) {
        if let Ok(mut slot) = self.shared.progress.lock() {
            *slot = Some(progress);
        }
    }
}

/// A task on a worker thread that ends with a `T` or an error message, reporting progress
/// of type `P` on the way.
#[derive(Debug)]
pub struct Job<T, P = ()> {
    shared: Arc<Shared<P>>,
    /// The worker, until its result is taken.
    handle: Option<JoinHandle<Result<T, String>>>,
    started: Instant,
    /// What runs, for the thread's name and the message of a worker that stops without a
    /// result (e.g. "the reach envelope").
    name: String,
}

impl<T: Send + 'static, P: Send + 'static> Job<T, P> {
    /// Starts `work` on a new thread named `name`. `work` gets the job's context to poll the
    /// cancel flag and report progress, and returns the result or an error message.
    ///
    /// Errors: the thread could not be started.
    pub fn spawn<F>(name: &str, work: F) -> std::io::Result<Job<T, P>>
    where
        F: FnOnce(&JobContext<P>) -> Result<T, String> + Send + 'static,
    {
        let shared = Arc::new(Shared {
            cancelled: AtomicBool::new(false),
            progress: Mutex::new(None),
        });
        let context = JobContext {
            shared: Arc::clone(&shared),
        };
        let handle = std::thread::Builder::new()
            .name(name.to_owned())
            .spawn(move || work(&context))?;
        Ok(Job {
            shared,
            handle: Some(handle),
            started: Instant::now(),
            name: name.to_owned(),
        })
    }
}

impl<T, P> Job<T, P> {
    /// The worker's latest progress report, if any.
    pub fn progress(&self) -> Option<P>
    where
        P: Clone,
    {
        self.shared.progress.lock().ok().and_then(|p| p.clone())
    }

    /// Seconds since the job started.
    pub fn elapsed_s(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// Asks the worker to stop (it sees [`JobContext::cancelled`]).
    pub fn cancel(&self) {
        self.shared.cancelled.store(true, Ordering::Relaxed);
    }

    /// Whether the worker has returned and its result not been taken yet.
    pub fn finished(&self) -> bool {
        self.handle.as_ref().is_some_and(JoinHandle::is_finished)
    }

    /// The result once the worker has returned (once; `None` before and after): the worker's
    /// value or error, or an error when it stopped without a result (it panicked).
    pub fn poll(&mut self) -> Option<Result<T, String>> {
        if !self.finished() {
            return None;
        }
        let handle = self.handle.take()?;
        Some(match handle.join() {
            Ok(result) => result,
            Err(_) => Err(format!("{} stopped without a result", self.name)),
        })
    }

    /// The result of the job in `slot` once its worker has returned ([`Job::poll`]); the slot
    /// is then emptied.
    pub fn take_finished(slot: &mut Option<Job<T, P>>) -> Option<Result<T, String>> {
        let result = slot.as_mut()?.poll()?;
        *slot = None;
        Some(result)
    }
}

impl<T, P> Drop for Job<T, P> {
    fn drop(&mut self) {
        self.cancel();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn wait<T, P>(slot: &mut Option<Job<T, P>>) -> Result<T, String> {
        let t0 = Instant::now();
        loop {
            if let Some(r) = Job::take_finished(slot) {
                return r;
            }
            assert!(t0.elapsed().as_secs() < 30, "the job did not finish");
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    #[test]
    fn a_job_reports_progress_and_returns_its_result_once() {
        let (go, gate) = std::sync::mpsc::channel::<()>();
        let mut job = Some(
            Job::spawn("counting", move |cx: &JobContext<usize>| {
                cx.report(1);
                cx.report(2);
                gate.recv().map_err(|e| e.to_string())?;
                Ok("done")
            })
            .expect("thread"),
        );
        let t0 = Instant::now();
        while job.as_ref().and_then(Job::progress) != Some(2) {
            assert!(t0.elapsed().as_secs() < 30, "no progress");
            std::thread::sleep(Duration::from_millis(2));
        }
        assert!(Job::take_finished(&mut job).is_none(), "still waiting");
        go.send(()).expect("worker");
        assert_eq!(wait(&mut job), Ok("done"));
        assert!(job.is_none(), "the slot is emptied");
    }

    #[test]
    fn dropping_a_job_cancels_it_and_errors_and_panics_are_messages() {
        let (seen, saw) = std::sync::mpsc::channel();
        let job = Job::<(), ()>::spawn("cancelled", move |cx| {
            while !cx.cancelled() {
                std::thread::sleep(Duration::from_millis(1));
            }
            let _ = seen.send(());
            Err("cancelled".into())
        })
        .expect("thread");
        drop(job);
        saw.recv_timeout(Duration::from_secs(30))
            .expect("the worker saw the cancel flag");

        let mut failed =
            Some(Job::<(), ()>::spawn("failing", |_| Err("bad input".into())).unwrap());
        assert_eq!(wait(&mut failed), Err("bad input".into()));
        let mut panicked = Some(
            Job::<(), ()>::spawn("the test worker", |_| panic!("worker panic")).expect("thread"),
        );
        assert_eq!(
            wait(&mut panicked),
            Err("the test worker stopped without a result".into())
        );
    }
}
