//! Property tests of the reward engine with a seeded generator: well over
//! 100,000 generated responses (random bytes, tag soup, huge numbers, nested
//! tags, unicode, megabyte texts) against targets of every task and mode, and
//! tens of thousands of malformed target documents. The engine must never
//! panic, every score must be finite and within [0, 1], and a rejected
//! target must name a field.

use pigeon::reward::{
    Answer, Confirmation, RewardConfig, Selection, SelectionMode, StairWay, Target, parse_answer, score,
};
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

const PIECES: &[&str] = &[
    "<think>",
    "</think>",
    "<answer>",
    "</answer>",
    "< answer >",
    "< / think >",
    "<THINK>",
    "</ANSWER >",
    "<answer id=1>",
    "<<",
    ">>",
    "<",
    ">",
    "/",
    "</",
    "Marker",
    "marker 3",
    "Final answer:",
    "**",
    "`",
    "#",
    "-",
    "--",
    ".",
    ",",
    "0",
    "1",
    "2",
    "3",
    "7",
    "007",
    "-1",
    "-0",
    "4294967296",
    "99999999999999999999999999",
    "True",
    "false",
    "Unconfirmed",
    "Outdoor",
    "yes",
    "No.",
    "up",
    "Down.",
    "none",
    "stair",
    "maybe",
    "NaN",
    "1e400",
    "3.5",
    "\u{FF19}",
    "\u{3002}",
    "\u{00A0}",
    "\u{2028}",
    "\u{0085}",
    "\u{FFFD}",
    "\u{0}",
    "\u{1F6AA}",
    "客厅",
    " ",
    "\n",
    "\t",
    "\r\n",
    "\u{b}",
    "\u{c}",
];

fn targets() -> Vec<Answer> {
    let sel = |c: Vec<u32>, d: Vec<Option<f64>>| Selection {
        candidates: c,
        distances: d,
    };
    vec![
        Answer::new(Target::FrontierSelect(sel(
            vec![1, 2, 3, 4],
            vec![Some(2.0), Some(4.0), Some(10.0), None],
        ))),
        Answer::new(Target::FrontierSelect(sel(vec![3], vec![Some(1.5)]))),
        Answer::new(Target::StairSelect(sel(vec![1, 2], vec![None, None]))),
        Answer::new(Target::StairSelect(sel(
            vec![1, 2, 3],
            vec![Some(5.0), Some(5.0), Some(5.0)],
        ))),
        Answer::new(Target::ObjectConfirm(Confirmation::new(500, 10_000))),
        Answer::new(Target::ObjectConfirm(Confirmation::new(50, 10_000))),
        Answer::new(Target::ObjectConfirm(Confirmation::new(0, 10_000))),
        Answer::new(Target::FloorSwitch { should_switch: true }),
        Answer::new(Target::StagnationBan { should_ban: false }),
        Answer::new(Target::StairType { stair: StairWay::Up }),
        Answer::new(Target::StairType {
            stair: StairWay::NotStair,
        }),
    ]
}

fn configs() -> Vec<RewardConfig> {
    let mode = |selection_mode| RewardConfig {
        selection_mode,
        ..RewardConfig::default()
    };
    vec![
        RewardConfig::default(),
        mode(SelectionMode::Binary),
        mode(SelectionMode::Random),
        RewardConfig {
            format_weight: 0.5,
            think_tag: "reasoning".into(),
            answer_tag: "action".into(),
            ..RewardConfig::default()
        },
    ]
}

/// One generated response; `big` allows the rare megabyte-sized one.
fn response(rng: &mut ChaCha8Rng, big: bool) -> String {
    match rng.random_range(0..10) {
        // Random bytes, made UTF-8 the way a decoder with replacement would.
        0 => {
            let mut bytes = vec![0u8; rng.random_range(0..400)];
            rng.fill_bytes(&mut bytes);
            String::from_utf8_lossy(&bytes).into_owned()
        }
        // Random unicode scalar values.
        1 => (0..rng.random_range(0..200))
            .filter_map(|_| char::from_u32(rng.random_range(0..0x11_0000)))
            .collect(),
        // A huge response: one piece repeated to about a megabyte, sometimes well formed.
        2 if big => {
            let piece = PIECES[rng.random_range(0..PIECES.len())];
            let body = piece.repeat((1 << 20) / piece.len().max(1));
            if rng.random_bool(0.5) {
                format!("<think>{body}</think><answer>1</answer>")
            } else {
                body
            }
        }
        // Nested tags.
        3 => {
            let depth = rng.random_range(1..50);
            let mut s = "<think>".repeat(depth);
            s.push_str(PIECES[rng.random_range(0..PIECES.len())]);
            s.push_str(&"</think>".repeat(rng.random_range(0..depth + 1)));
            s.push_str("<answer>");
            s.push_str(&rng.random_range(0..6).to_string());
            s.push_str(&"</answer>".repeat(rng.random_range(0..3)));
            s
        }
        // Tag soup from the pieces, sometimes inside a well-formed frame.
        _ => {
            let mut s = String::new();
            for _ in 0..rng.random_range(0..40) {
                s.push_str(PIECES[rng.random_range(0..PIECES.len())]);
            }
            if rng.random_bool(0.3) {
                s = format!("<think>reasoning</think><answer>{s}</answer>");
            }
            s
        }
    }
}

fn check(s: &pigeon::reward::Score, cfg: &RewardConfig, what: &dyn Fn() -> String) {
    let in_unit = |x: f64| x.is_finite() && (0.0..=1.0).contains(&x);
    assert!(in_unit(s.overall) && in_unit(s.accuracy), "{s:?} for {}", what());
    assert!(s.format == 0.0 || s.format == 1.0, "{s:?} for {}", what());
    let w = cfg.format_weight;
    assert!(
        (s.overall - ((1.0 - w) * s.accuracy + w * s.format)).abs() < 1e-12,
        "{s:?}"
    );
}

#[test]
fn reward_engine_survives_120k_generated_responses() {
    let _shared = TIMING.read();
    let mut rng = ChaCha8Rng::seed_from_u64(0x9e0_2026);
    let targets = targets();
    let configs = configs();
    let mut scored = 0usize;
    for i in 0..120_000 {
        let text = response(&mut rng, i % 2_000 == 0);
        let answer = &targets[i % targets.len()];
        let cfg = &configs[(i / targets.len()) % configs.len()];
        let s = score(&text, answer, cfg);
        check(&s, cfg, &|| format!("{:?}", &text[..text.len().min(300)]));
        // Reproducible: the same input gives the same score (the random mode included).
        assert_eq!(s, score(&text, answer, cfg));
        scored += 1;
    }
    assert_eq!(scored, 120_000);
}

/// Valid documents of every task, the seeds of the malformed ones.
const VALID: &[&str] = &[
    r#"{"v":1,"task":"frontier_select","goal":"bed","candidates":[1,2,3],"distances":[4.5,null,7]}"#,
    r#"{"v":1,"task":"stair_select","candidates":[2],"distances":[0.5]}"#,
    r#"{"v":1,"task":"object_confirm","pixel_count":120,"image_pixels":10000,"present_threshold":0.01,"absent_threshold":0.0005}"#,
    r#"{"v":1,"task":"floor_switch","should_switch":false}"#,
    r#"{"v":1,"task":"stagnation_ban","should_ban":true}"#,
    r#"{"v":1,"task":"stair_type","goal":"sofa","stair":"down"}"#,
];

const TOKENS: &[&str] = &[
    "-1",
    "1e400",
    "-1e400",
    "NaN",
    "Infinity",
    "null",
    "true",
    "\"x\"",
    "[]",
    "{}",
    "1.5",
    "0",
    "2",
    "1.0",
    "4294967296",
    "18446744073709551616",
    "1e-400",
    "\"\\ud800\"",
    "[1,1]",
    "[null]",
    "\"v\"",
    ",",
    ":",
    "}",
    "]",
    "\"task\"",
    "\"teleport\"",
    "\"candidates\"",
    "\"distances\"",
    "\"stair\"",
    "\"none\"",
];

fn mutate(rng: &mut ChaCha8Rng, doc: &str) -> String {
    let mut s = doc.to_string();
    for _ in 0..rng.random_range(1..4) {
        let mut at = rng.random_range(0..=s.len());
        while !s.is_char_boundary(at) {
            at -= 1;
        }
        match rng.random_range(0..5) {
            0 => s.truncate(at),
            1 => {
                let end = (at + rng.random_range(1..8)).min(s.len());
                let mut end = end;
                while !s.is_char_boundary(end) {
                    end -= 1;
                }
                s.replace_range(at..end, "");
            }
            2 => s.insert_str(at, TOKENS[rng.random_range(0..TOKENS.len())]),
            3 => {
                // Replace one value after a colon with a random token.
                if let Some(colon) = s[at..].find(':').map(|c| c + at + 1) {
                    let end = s[colon..].find([',', '}']).map_or(s.len(), |e| e + colon);
                    s.replace_range(colon..end, TOKENS[rng.random_range(0..TOKENS.len())]);
                }
            }
            _ => s.insert(at, char::from_u32(rng.random_range(0..0x800)).unwrap_or('?')),
        }
    }
    s
}

#[test]
fn reward_engine_survives_60k_malformed_targets() {
    let _shared = TIMING.read();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let cfg = RewardConfig::default();
    let (mut accepted, mut rejected) = (0usize, 0usize);
    for i in 0..60_000 {
        let doc = mutate(&mut rng, VALID[i % VALID.len()]);
        match parse_answer(&doc) {
            Ok(answer) => {
                // Whatever parses also passes validation and serialises back to itself.
                answer.validate().expect("a parsed answer is valid");
                assert_eq!(parse_answer(&answer.to_json()).as_ref(), Ok(&answer), "{doc}");
                let text = response(&mut rng, false);
                check(&score(&text, &answer, &cfg), &cfg, &|| doc.clone());
                accepted += 1;
            }
            Err(e) => {
                assert!(!e.field().is_empty(), "{doc}: {e}");
                assert!(!e.to_string().is_empty());
                rejected += 1;
            }
        }
    }
    assert!(rejected > 30_000, "mutations too gentle: {rejected} rejected");
    assert!(accepted > 500, "mutations too harsh: {accepted} accepted");
}

#[test]
fn reward_engine_survives_unvalidated_targets_and_configs() {
    let _shared = TIMING.read();
    // Targets built in code skip parse_answer; scoring them must still be safe.
    let odd = [
        Selection {
            candidates: vec![],
            distances: vec![],
        },
        Selection {
            candidates: vec![1, 2],
            distances: vec![Some(1.0)],
        },
        Selection {
            candidates: vec![1],
            distances: vec![Some(f64::NAN)],
        },
        Selection {
            candidates: vec![1, 2],
            distances: vec![Some(f64::INFINITY), Some(-3.0)],
        },
        Selection {
            candidates: vec![1, 1],
            distances: vec![Some(1.0), Some(2.0)],
        },
    ];
    let confirmations = [
        Confirmation {
            pixel_count: 5,
            image_pixels: 0,
            present_threshold: f64::NAN,
            absent_threshold: 2.0,
        },
        Confirmation {
            pixel_count: u64::MAX,
            image_pixels: 1,
            present_threshold: 0.0,
            absent_threshold: 0.0,
        },
    ];
    let cfgs = [
        RewardConfig {
            format_weight: f64::NAN,
            ..RewardConfig::default()
        },
        RewardConfig {
            format_weight: 7.0,
            think_tag: String::new(),
            answer_tag: String::new(),
            ..RewardConfig::default()
        },
        RewardConfig {
            selection_mode: SelectionMode::Binary,
            ..RewardConfig::default()
        },
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for cfg in &cfgs {
        for _ in 0..2_000 {
            let text = response(&mut rng, false);
            for s in &odd {
                let s = score(&text, &Answer::new(Target::FrontierSelect(s.clone())), cfg);
                assert!(s.overall.is_finite() && (0.0..=1.0).contains(&s.overall), "{s:?}");
                assert!((0.0..=1.0).contains(&s.accuracy), "{s:?}");
            }
            for c in &confirmations {
                let s = score(&text, &Answer::new(Target::ObjectConfirm(c.clone())), cfg);
                assert!(s.overall.is_finite() && (0.0..=1.0).contains(&s.overall), "{s:?}");
            }
        }
    }
}

/// Taken for writing by the timing test, for reading by the others: the
/// other tests of this file keep both cores and the caches busy, which slows
/// the long texts (out of cache) more than the short ones.
static TIMING: std::sync::RwLock<()> = std::sync::RwLock::new(());

/// Texts of about `n` bytes built to make a backtracking or rescanning
/// parser go quadratic.
fn adversarial_texts(n: usize) -> Vec<String> {
    vec![
        format!("<{}", " ".repeat(n)),
        format!("< / {}", " ".repeat(n)),
        "< ".repeat(n / 2),
        format!("<{}", "a".repeat(n)),
        "<".repeat(n),
        "<think>".repeat(n / 7),
        "</answer>".repeat(n / 9),
        format!("<answer>{}</answer>", "1 ".repeat(n / 2)),
        format!("<answer>{}", "marker ".repeat(n / 7)),
        "-".repeat(n) + "1",
    ]
}

#[test]
fn reward_engine_survives_adversarial_megabytes() {
    let _shared = TIMING.read();
    let cfg = RewardConfig::default();
    let texts = adversarial_texts(1 << 20);
    for answer in targets() {
        for text in &texts {
            check(&score(text, &answer, &cfg), &cfg, &|| text[..40].to_string());
        }
    }
}

/// Scoring time grows linearly with the response: each adversarial text at
/// 16 times the length takes at most 48 times as long (linear is 16, a
/// quadratic scan 256). It runs alone in this file (`TIMING`), the two
/// sizes are timed in turns and the best run of each is kept, so a busy
/// machine slows both alike rather than failing the test.
#[test]
fn reward_engine_time_is_linear_in_the_response_length() {
    let _alone = TIMING.write();
    const SMALL: usize = 1 << 14;
    const GROWTH: usize = 16;
    const MAX_RATIO: f64 = 48.0;
    const RUNS: usize = 9;
    let cfg = RewardConfig::default();
    let answers = targets();
    let time = |text: &str| {
        let t = std::time::Instant::now();
        for answer in &answers {
            std::hint::black_box(score(std::hint::black_box(text), answer, &cfg));
        }
        t.elapsed().as_secs_f64()
    };
    let small = adversarial_texts(SMALL);
    let large = adversarial_texts(SMALL * GROWTH);
    for (short, long) in small.iter().zip(&large) {
        let (mut a, mut b) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..RUNS {
            a = a.min(time(short));
            b = b.min(time(long));
        }
        // A floor of 20 µs keeps a text the engine skips in nanoseconds from
        // turning timer noise into a ratio.
        let ratio = b / a.max(20e-6);
        assert!(
            ratio < MAX_RATIO,
            "{:?}...: {} bytes took {:.1} µs, {} bytes {:.1} µs ({ratio:.0} times for {GROWTH} times the text)",
            &short[..20],
            short.len(),
            a * 1e6,
            long.len(),
            b * 1e6
        );
    }
}
