//! The README's TOML blocks are real configs: the first parses as the solver config and the
//! second as a DDPG config, and the values they show are the defaults (so the README cannot drift
//! from the code unnoticed).

use mfrl::config::Config;
use mfrl::exact::reference::ReferenceSettings;
use mfrl::learn::ddpg::DdpgConfig;
use mfrl::model::cyber::CyberParams;
use mfrl::model::swarm::SwarmParams;

fn toml_blocks() -> Vec<String> {
    let text = include_str!("../README.md");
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
    assert_eq!(blocks.len(), 2, "two TOML blocks in the README");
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
}
