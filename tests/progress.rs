//! Progress in a log: an ensemble's plain lines, routed away from stderr the way the Python
//! module routes them (one process-wide route, so this binary holds one test).

use std::sync::{Arc, Mutex};
use std::time::Duration;

use shepherd::observe::{progress_line, route_progress_lines, ProgressMode};
use shepherd::study::Ensemble;

#[test]
fn an_ensemble_in_a_log_reports_runs_done_also_while_none_ends() {
    let seen = Arc::new(Mutex::new(Vec::<String>::new()));
    let into = seen.clone();
    assert!(route_progress_lines(move |l| into
        .lock()
        .unwrap()
        .push(l.into())));
    assert!(!route_progress_lines(|_| {}), "the first route stays");
    progress_line("a line");
    assert_eq!(seen.lock().unwrap().as_slice(), ["a line"]);
    seen.lock().unwrap().clear();

    // Three tasks of 150 ms on one worker, lines at most every 20 ms: the runner wakes
    // between results, so lines come while no task ends, "0/3" among them.
    let ensemble = Ensemble::new(Some(1), Ensemble::no_interrupt()).with_progress(
        "tasks",
        Some(ProgressMode::Lines(Duration::from_millis(20))),
    );
    let tasks = [1u32, 2, 3];
    let ran = ensemble
        .run(
            &tasks,
            |_| 1.0,
            |&t, _| {
                std::thread::sleep(Duration::from_millis(150));
                Ok(Some(t))
            },
            |_, r| r.map(|t| format!("task {t}")),
        )
        .unwrap();
    assert_eq!(ran.done, 3);
    let lines = seen.lock().unwrap().clone();
    let done: Vec<usize> = lines
        .iter()
        .map(|l| {
            let rest = l.strip_prefix("tasks: ").unwrap_or_else(|| panic!("{l}"));
            let (n, rest) = rest.split_once('/').unwrap();
            assert!(rest.starts_with("3 runs ("), "{l}");
            n.parse().unwrap()
        })
        .collect();
    assert!(done.windows(2).all(|w| w[0] <= w[1]), "{lines:?}");
    assert!(done.iter().filter(|&&n| n == 0).count() >= 2, "{lines:?}");
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("tasks: 1/3") && l.ends_with("(task 1)")),
        "a line names the last run done: {lines:?}"
    );
    assert!(lines.len() >= 10, "{lines:?}");
}
