//! Training curves: one CSV row per SGD step (the batch's loss and accuracies) with the
//! held-out set's loss and accuracies on the steps it was evaluated, kept beside the
//! checkpoint as `curves.csv` and drawn to `curves.png`.

use crate::train::{HeldOut, StepStats};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

pub const CSV: &str = "curves.csv";
pub const PNG: &str = "curves.png";

/// One step's row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub step: usize,
    pub learning_rate: f64,
    pub train: StepStats,
    pub held_out: Option<HeldOut>,
}

pub struct Curves {
    dir: PathBuf,
    levels: usize,
    pub rows: Vec<Row>,
}

fn header(levels: usize) -> String {
    let mut h = vec!["step".to_string(), "learning_rate".into(), "train_loss".into()];
    h.extend((0..levels).map(|l| format!("train_level{l}_exact")));
    h.extend(["train_open".into(), "train_collide".into(), "val_samples".into(), "val_loss".into()]);
    h.extend((0..levels).map(|l| format!("val_level{l}_exact")));
    h.extend((0..levels).map(|l| format!("val_level{l}_near")));
    h.extend(["val_open".into(), "val_collide".into()]);
    h.join(",")
}

fn line(r: &Row) -> String {
    // Shortest round-trip forms: a resumed run reads back exactly what it wrote.
    let mut v = vec![r.step.to_string(), r.learning_rate.to_string(), r.train.loss.to_string()];
    v.extend(r.train.level_accuracy.iter().map(|a| a.to_string()));
    v.extend([r.train.open_accuracy.to_string(), r.train.collide_accuracy.to_string()]);
    let levels = r.train.level_accuracy.len();
    match &r.held_out {
        Some(h) => {
            v.extend([h.samples.to_string(), h.loss.to_string()]);
            v.extend(h.level_exact.iter().chain(&h.level_near).map(|a| a.to_string()));
            v.extend([h.open_accuracy.to_string(), h.collide_accuracy.to_string()]);
        }
        None => v.extend(std::iter::repeat_n(String::new(), 4 + 2 * levels)),
    }
    v.join(",")
}

fn parse(path: &Path, n: usize, text: &str, levels: usize) -> Result<Row, String> {
    let bad = |what: &str| format!("{}: line {n}: {what}", path.display());
    let f: Vec<&str> = text.split(',').collect();
    if f.len() != 9 + 3 * levels {
        return Err(bad(&format!("{} fields, not {}", f.len(), 9 + 3 * levels)));
    }
    let num =
        |i: usize| f[i].parse::<f64>().map_err(|_| bad(&format!("field {} is not a number: \"{}\"", i + 1, f[i])));
    let step = f[0].parse::<usize>().map_err(|_| bad("the step is not a count"))?;
    let train = StepStats {
        step,
        loss: num(2)?,
        level_accuracy: (0..levels).map(|l| num(3 + l)).collect::<Result<_, _>>()?,
        open_accuracy: num(3 + levels)?,
        collide_accuracy: num(4 + levels)?,
    };
    let v = 5 + levels;
    let held_out = if f[v].is_empty() {
        None
    } else {
        Some(HeldOut {
            samples: f[v].parse::<usize>().map_err(|_| bad("val_samples is not a count"))?,
            loss: num(v + 1)?,
            level_exact: (0..levels).map(|l| num(v + 2 + l)).collect::<Result<_, _>>()?,
            level_near: (0..levels).map(|l| num(v + 2 + levels + l)).collect::<Result<_, _>>()?,
            open_accuracy: num(v + 2 + 2 * levels)?,
            collide_accuracy: num(v + 3 + 2 * levels)?,
        })
    };
    Ok(Row { step, learning_rate: num(1)?, train, held_out })
}

impl Curves {
    /// The curves of a run at step `step` in `dir`: the rows already there up to that step
    /// when resuming (rows past the checkpoint belong to steps that will be run again), else
    /// none. A file that does not parse is an error naming its line, and is left as it is.
    pub fn open(dir: &Path, levels: usize, step: usize) -> Result<Self, String> {
        let path = dir.join(CSV);
        let mut rows = Vec::new();
        if step > 0 {
            if let Ok(text) = std::fs::read_to_string(&path) {
                let mut lines = text.lines();
                if lines.next() != Some(header(levels).as_str()) {
                    return Err(format!(
                        "{}: not the curves of a {levels}-level model (its header differs)",
                        path.display()
                    ));
                }
                for (i, l) in lines.enumerate() {
                    let r = parse(&path, i + 2, l, levels)?;
                    if r.step <= step {
                        rows.push(r);
                    }
                }
            }
        }
        Ok(Self { dir: dir.to_path_buf(), levels, rows })
    }

    pub fn push(&mut self, row: Row) {
        self.rows.push(row);
    }

    /// Writes the CSV (atomically) and the plot.
    pub fn write(&self) -> Result<(), String> {
        std::fs::create_dir_all(&self.dir).map_err(|e| format!("{}: {e}", self.dir.display()))?;
        let mut text = header(self.levels) + "\n";
        for r in &self.rows {
            text += &line(r);
            text.push('\n');
        }
        let path = self.dir.join(CSV);
        let tmp = self.dir.join(format!("{CSV}.tmp"));
        std::fs::write(&tmp, text)
            .and_then(|_| std::fs::rename(&tmp, &path))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let png = self.dir.join(PNG);
        self.plot(&png).map_err(|e| format!("{}: {e}", png.display()))
    }

    fn plot(&self, path: &Path) -> Result<(), Box<dyn std::error::Error>> {
        // Without a system font the lines are drawn without text, as the success charts are.
        let text = harness::eval::plot::register_font();
        let root = BitMapBackend::new(path, (1000, 420)).into_drawing_area();
        root.fill(&WHITE)?;
        let (left, right) = root.split_horizontally(500);
        let last = self.rows.last().map_or(1, |r| r.step).max(1) as f64;
        // The batch's loss is noisy (a few samples); a trailing mean over 25 steps shows the trend.
        let train_loss: Vec<(f64, f64)> = (0..self.rows.len())
            .map(|i| {
                let w = &self.rows[i.saturating_sub(24)..=i];
                (self.rows[i].step as f64, w.iter().map(|r| r.train.loss).sum::<f64>() / w.len() as f64)
            })
            .collect();
        let held: Vec<(usize, &HeldOut)> =
            self.rows.iter().filter_map(|r| r.held_out.as_ref().map(|h| (r.step, h))).collect();
        let val_loss: Vec<(f64, f64)> = held.iter().map(|(s, h)| (*s as f64, h.loss)).collect();
        let top = train_loss.iter().chain(&val_loss).map(|p| p.1).fold(1e-3f64, f64::max) * 1.05;
        let mut builder = ChartBuilder::on(&left);
        builder.margin(10);
        if text {
            builder.caption("loss (blue: batch, mean of 25 steps; red: held out)", ("sans-serif", 15));
            builder.x_label_area_size(30).y_label_area_size(50);
        }
        let mut chart = builder.build_cartesian_2d(0f64..last, 0f64..top)?;
        if text {
            chart.configure_mesh().x_desc("step").draw()?;
        }
        chart.draw_series(LineSeries::new(train_loss, &BLUE))?;
        chart.draw_series(LineSeries::new(val_loss.clone(), &RED))?;
        chart.draw_series(val_loss.iter().map(|&p| Circle::new(p, 3, RED.filled())))?;
        let mut builder = ChartBuilder::on(&right);
        builder.margin(10);
        if text {
            builder.caption(
                "held-out accuracy per level (solid: exact; dashed: within a cell and a spacing)",
                ("sans-serif", 13),
            );
            builder.x_label_area_size(30).y_label_area_size(40);
        }
        let mut acc = builder.build_cartesian_2d(0f64..last, 0f64..1.02f64)?;
        if text {
            acc.configure_mesh().x_desc("step").draw()?;
        }
        for l in 0..self.levels {
            let color = Palette99::pick(l).to_rgba();
            let exact: Vec<(f64, f64)> = held.iter().map(|(s, h)| (*s as f64, h.level_exact[l])).collect();
            let near: Vec<(f64, f64)> = held.iter().map(|(s, h)| (*s as f64, h.level_near[l])).collect();
            let series = acc.draw_series(LineSeries::new(exact, color.stroke_width(2)))?;
            if text {
                series
                    .label(format!("level {l}"))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
            }
            acc.draw_series(DashedLineSeries::new(near, 4, 3, color.into()))?;
        }
        if text && self.levels > 0 {
            acc.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
        }
        root.present()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(step: usize, held: bool) -> Row {
        Row {
            step,
            learning_rate: 1e-3,
            train: StepStats {
                step,
                loss: 10.0 / step as f64,
                level_accuracy: vec![0.25, 0.5],
                open_accuracy: 1.0,
                collide_accuracy: 0.75,
            },
            held_out: held.then(|| HeldOut {
                samples: 12,
                loss: 5.0 / step as f64,
                level_exact: vec![0.5, 0.25],
                level_near: vec![0.75, 0.5],
                open_accuracy: 0.5,
                collide_accuracy: 1.0,
            }),
        }
    }

    #[test]
    fn rows_read_back_and_a_resume_drops_steps_past_the_checkpoint() {
        let tmp = tempfile::Builder::new().prefix("kt-curves-").tempdir().unwrap();
        let dir = tmp.path().join("ckpt");
        let mut c = Curves::open(&dir, 2, 0).unwrap();
        for s in 1..=30 {
            c.push(row(s, s % 10 == 0));
        }
        c.write().unwrap();
        assert!(dir.join(PNG).is_file());
        let back = Curves::open(&dir, 2, 20).unwrap();
        assert_eq!(back.rows.len(), 20);
        assert_eq!(back.rows[9], row(10, true));
        assert_eq!(back.rows[10], row(11, false));
        // A fresh run (step 0) starts empty whatever is there.
        assert!(Curves::open(&dir, 2, 0).unwrap().rows.is_empty());
        // A model of another depth, or a damaged line, is refused by file and line.
        let e = Curves::open(&dir, 3, 20).err().unwrap();
        assert!(e.contains("curves.csv") && e.contains("3-level"), "{e}");
        let text = std::fs::read_to_string(dir.join(CSV)).unwrap().replacen(",0.25,", ",x,", 1);
        std::fs::write(dir.join(CSV), text).unwrap();
        let e = Curves::open(&dir, 2, 20).err().unwrap();
        assert!(e.contains("line 2") && e.contains("\"x\""), "{e}");
    }
}
