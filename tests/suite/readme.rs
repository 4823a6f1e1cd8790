//! The README's TOML blocks are real configs: the first parses as the solver config and the
//! second as a DDPG config, and the values they show are the defaults; the third is a model file
//! that defines the same model as models/sis.toml (so the README cannot drift from the code
//! unnoticed).

use mfrl::config::Config;
use mfrl::exact::reference::ReferenceSettings;
use mfrl::learn::ddpg::DdpgConfig;
use mfrl::model::cyber::CyberParams;
use mfrl::model::declared::Declared;
use mfrl::model::swarm::SwarmParams;
use mfrl::model::MeanFieldModel;
use mfrl::simplex::SimplexGrid;
use std::path::Path;

fn toml_blocks() -> Vec<String> {
    let text = include_str!("../../README.md");
    let mut out = Vec::new();
    let mut cur: Option<String> = None;
    for line in text.lines() {
        match (&mut cur, line.trim_start()) {
            (None, "```toml") => cur = Some(String::new()),
            (Some(_), "```") => out.push(cur.take().unwrap()),
            (Some(c), _) => {
                c.push_str(line);
                c.push('\n');
            }
            _ => {}
        }
    }
    out
}

#[test]
fn readme_configs_parse_and_show_the_defaults() {
    let blocks = toml_blocks();
    assert_eq!(blocks.len(), 3, "three TOML blocks in the README");
    let cfg = Config::from_toml(&blocks[0], "README.md").unwrap();
    // the block shows one non-default: an example of common noise
    assert!(cfg.cyber.common_noise.is_some());
    let mut cyber = cfg.cyber.clone();
    cyber.common_noise = None;
    assert_eq!(cyber, CyberParams::default());
    assert_eq!(cfg.swarm, SwarmParams::default());
    assert_eq!(cfg.reference, ReferenceSettings::default());
    let file = Config::from_toml(&blocks[1], "README.md").unwrap();
    assert_eq!(file.ddpg.unwrap(), DdpgConfig::default());
    // the model file of "Define a model" is models/sis.toml: the same steps and rewards, bit for
    // bit, at every point of a grid, for every feedback and noise outcome
    let shown = Declared::from_toml(&blocks[2], "README.md").unwrap();
    let shipped = Declared::load(Path::new("models/sis.toml")).unwrap();
    assert_eq!(shown.n_feedbacks(), shipped.n_feedbacks());
    assert_eq!(shown.noise_probs(), shipped.noise_probs());
    assert_eq!(shown.gamma(), shipped.gamma());
    let grid = SimplexGrid::new(12, 2).unwrap();
    let (mut a, mut b) = (vec![0.0; 2], vec![0.0; 2]);
    for i in 0..grid.size() {
        let mu = grid.point(i);
        for j in 0..shown.n_feedbacks() {
            assert_eq!(
                shown.reward(&mu, j).to_bits(),
                shipped.reward(&mu, j).to_bits()
            );
            for e in 0..shown.noise_probs().len() {
                shown.step(&mu, j, e, &mut a);
                shipped.step(&mu, j, e, &mut b);
                assert_eq!(a, b, "step at {mu:?}, feedback {j}, noise {e}");
            }
        }
    }
}
