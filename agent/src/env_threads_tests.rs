//! The env threads: calls run in the order they were made, a panicking call loses only its env, and dropping the
//! pool finishes what was queued.

use std::sync::{Arc, Mutex};

use praxis_envs::Env;

use crate::env_threads::{EnvCalls, EnvThreads};

fn house() -> Box<dyn Env> {
    Box::new(praxis_house::HouseWorld::new(praxis_house::HouseConfig::default()))
}

#[test]
fn one_thread_runs_calls_first_come_first_served_and_a_panic_loses_only_its_env() {
    // A current-thread runtime polls spawned tasks in the order they were spawned, so the calls are made in
    // order 1..8 while the thread is held by call 0; it must then run them in that order.
    let runtime = tokio::runtime::Builder::new_current_thread().build().unwrap();
    let calls = Arc::new(EnvCalls::Pool(EnvThreads::new(1).unwrap()));
    let order = Arc::new(Mutex::new(Vec::new()));
    let (open, gate) = std::sync::mpsc::channel::<()>();
    runtime.block_on(async {
        let spawn = |i: usize, gate: Option<std::sync::mpsc::Receiver<()>>| {
            let (calls, order) = (calls.clone(), order.clone());
            tokio::spawn(async move {
                calls
                    .run(house(), move |_| {
                        if let Some(gate) = gate {
                            gate.recv().unwrap();
                        }
                        order.lock().unwrap().push(i);
                        i * 10
                    })
                    .await
                    .map(|(_, v)| v)
            })
        };
        let mut tasks = vec![spawn(0, Some(gate))];
        tokio::task::yield_now().await;
        tasks.extend((1..8).map(|i| spawn(i, None)));
        for _ in 0..4 {
            tokio::task::yield_now().await;
        }
        open.send(()).unwrap();
        for (i, task) in tasks.into_iter().enumerate() {
            assert_eq!(task.await.unwrap(), Some(i * 10));
        }
        assert_eq!(*order.lock().unwrap(), (0..8).collect::<Vec<_>>());
        let lost = calls.run(house(), |_| -> u32 { panic!("a simulator bug") }).await;
        assert!(lost.is_none(), "the panicking call's env is gone");
        let after = calls.run(house(), |e| e.name().to_string()).await;
        assert_eq!(after.map(|(_, name)| name).as_deref(), Some("house"), "the thread goes on");
    });
}

#[test]
fn threads_are_named_and_counted_and_dropping_the_pool_joins_them() {
    let pool = EnvThreads::new(3).unwrap();
    assert_eq!(pool.len(), 3);
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let calls = EnvCalls::Pool(pool);
    let name = runtime.block_on(calls.run(house(), |_| std::thread::current().name().map(str::to_string)));
    assert!(name.and_then(|(_, n)| n).is_some_and(|n| n.starts_with("praxis-env-")));
    drop(calls); // must not hang
    assert_eq!(EnvThreads::new(0).unwrap().len(), 1, "at least one thread");
}
