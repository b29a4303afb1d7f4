//! The short fuzz run of CI: 21,000 inputs (7,000 per target, seconds),
//! no panic, no failure, no oversized allocation.

use multirotor_fuzz::{alloc::Counting, run_named, TARGETS};

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[test]
fn short_run_finds_no_panic() {
    for t in TARGETS {
        let r = run_named(t, 20_260_101, 0, 7_000).expect("known target");
        println!("{}", r.line());
        for f in &r.findings {
            println!("  #{}: {}\n    input: {}", f.index, f.what, f.input);
        }
        assert_eq!(r.inputs, 7_000);
        assert!(
            r.passed(),
            "{t}: {} panics, {} failures",
            r.panics,
            r.failures
        );
        // the inputs reach both sides: some are accepted, some refused
        assert!(r.ok > 0 && r.err > 0, "{t}: ok {}, err {}", r.ok, r.err);
        assert!(
            r.largest_allocation > 0,
            "the counting allocator is installed"
        );
    }
}

#[test]
fn a_panic_is_caught_and_reported() {
    struct Boom;
    impl multirotor_fuzz::Target for Boom {
        type Input = u64;
        fn name(&self) -> &'static str {
            "boom"
        }
        fn generate(&mut self, rng: &mut multirotor_fuzz::rng::Rng) -> u64 {
            rng.next_u64() % 4
        }
        fn execute(&mut self, input: &u64) -> Result<(), String> {
            match input {
                0 => panic!("boom"),
                1 => Err("refused".into()),
                _ => Ok(()),
            }
        }
        fn describe(&self, input: &u64) -> String {
            input.to_string()
        }
    }
    let r = multirotor_fuzz::run(&mut Boom, 7, 0, 400);
    assert!(r.panics > 50 && r.err > 50 && r.ok > 100, "{r:?}");
    assert!(!r.passed());
    assert!(r.findings[0].what.contains("boom"), "{:?}", r.findings[0]);
    assert_eq!(r.findings[0].input, "0");
}
