//! `twinpick model summary`: the network's layers, output shapes and parameter counts.

use anyhow::Result;
use clap::{Args, Subcommand};
use twinpick_perception::classifier::summary::summarise;

#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Print each layer with its output shape and parameters, and the totals.
    Summary(SummaryArgs),
}

#[derive(Debug, Args)]
pub struct SummaryArgs {
    /// Number of classes (the Washington RGB-D set has 51).
    #[arg(long, default_value_t = 51)]
    pub classes: usize,
    /// Print JSON instead of the table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(command: &ModelCommand) -> Result<()> {
    let ModelCommand::Summary(args) = command;
    anyhow::ensure!(
        args.classes >= 2,
        "--classes: expected at least 2, got {}",
        args.classes
    );
    let s = summarise(args.classes, &burn::tensor::Device::flex());
    if args.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
        return Ok(());
    }
    println!(
        "{:<28} {:<22} {:>12}",
        "layer", "output (batch 1)", "parameters"
    );
    for l in &s.layers {
        let shape = format!("{:?}", l.shape);
        println!("{:<28} {:<22} {:>12}", l.name, shape, group(l.params));
    }
    println!(
        "total parameters:                 {:>12}",
        group(s.total_params)
    );
    println!(
        "without batch norm (the paper's): {:>12}",
        group(s.params_without_batch_norm())
    );
    println!(
        "batch norm scale and shift:       {:>12}",
        group(s.batch_norm_params)
    );
    Ok(())
}

/// 11684019 -> "11,684,019".
fn group(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}
