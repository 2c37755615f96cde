//! Every fuzz target on stable, in seconds: each input of the committed corpus
//! (`corpus/<target>/`, what the libFuzzer runs kept, minimised), each seed
//! (`seeds/<target>/`), then seeded mutations of the seeds — byte flips, insertions,
//! deletions, splices and cuts — so a change that makes a parser panic on near-valid
//! input fails `make test`, not only a fuzzing run.

use std::path::Path;

/// Mutations per seed (a few thousand executions per target).
const MUTATIONS: usize = 150;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        // xorshift64*
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const INTERESTING: [&[u8]; 10] =
    [b"-1", b"1e308", b"NaN", b"null", b"[]", b"{}", b"0", b"\"\"", b"-0.0", b"99999999999999999999"];

fn mutate(seed: &[u8], other: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut v = seed.to_vec();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(v.len() + 1);
        match rng.below(6) {
            0 if !v.is_empty() => {
                let i = at.min(v.len() - 1);
                v[i] ^= 1 << rng.below(8);
            }
            1 => v.insert(at, rng.next() as u8),
            2 if at < v.len() => {
                let n = rng.below(16).min(v.len() - at);
                v.drain(at..at + n);
            }
            3 => {
                let s = INTERESTING[rng.below(INTERESTING.len())];
                v.splice(at..at, s.iter().copied());
            }
            4 if !other.is_empty() => {
                let from = rng.below(other.len());
                let n = rng.below(64).min(other.len() - from);
                v.splice(at..at, other[from..from + n].iter().copied());
            }
            _ => v.truncate(at),
        }
    }
    v
}

fn inputs(dir: &Path) -> Vec<Vec<u8>> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .map(|r| r.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_file()).collect())
        .unwrap_or_default();
    files.sort();
    files.iter().map(|f| std::fs::read(f).expect("seed")).collect()
}

#[test]
fn every_target_survives_its_seeds_and_their_mutations() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (name, check) in hierrel_fuzz::TARGETS {
        let seeds = inputs(&root.join("seeds").join(name));
        assert!(!seeds.is_empty(), "no seeds for fuzz target {name}");
        // The committed corpus of the fuzzing runs (`corpus/<target>/`, minimised):
        // each input once, as a regression test of what libFuzzer found.
        let corpus = inputs(&root.join("corpus").join(name));
        corpus.iter().for_each(|c| check(c));
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ name.len() as u64);
        let mut runs = 0;
        for (i, s) in seeds.iter().enumerate() {
            check(s);
            let other = &seeds[(i + 1) % seeds.len()];
            for _ in 0..MUTATIONS {
                check(&mutate(s, other, &mut rng));
                runs += 1;
            }
        }
        eprintln!("{name}: {} seeds, {runs} mutations, {} corpus inputs", seeds.len(), corpus.len());
    }
}

/// The seeds of the configuration, card and weights targets are valid files, so the
/// mutations start from inputs that pass every check (and reach the round trips).
#[test]
fn the_config_card_and_weights_seeds_are_valid() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("seeds");
    for (dir, check) in [
        (
            "train_config",
            (|b: &[u8]| {
                let text = std::str::from_utf8(b).map_err(|e| e.to_string())?;
                hierrel_config::train::TrainConfig::from_toml(Path::new("seed.toml"), text)
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            }) as fn(&[u8]) -> Result<(), String>,
        ),
        ("model_card", |b| {
            let text = std::str::from_utf8(b).map_err(|e| e.to_string())?;
            hierrel_config::model::ModelCard::from_json(Path::new("model.json"), text)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }),
        ("safetensors", |b| hierrel_config::safetensors::parse(b, b.len() as u64).map(|_| ())),
    ] {
        let seeds = inputs(&root.join(dir));
        assert!(seeds.len() >= 2, "seeds/{dir}: expected seeds");
        for (i, s) in seeds.iter().enumerate() {
            check(s).unwrap_or_else(|e| panic!("seeds/{dir} #{i} is not valid: {e}"));
        }
    }
}
