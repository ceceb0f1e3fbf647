//! Leave-one-sequence-out cross-validation of parameter choices.
//!
//! Every candidate (one combination of the grid's values) is run on every
//! sequence (and, asked for, on every stride of it: every k-th frame). For
//! each sequence in turn, the candidate with the highest AUC averaged over
//! all the *other* sequences' runs is chosen, and the held-out sequence is
//! scored with it: the out-of-fold figure, which is what a choice made on
//! these sequences can be expected to do on footage it has not seen. Ties
//! go to the candidate listed first, so the grid's first values
//! (conventionally the published behaviour) win a tie.

use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
pub enum GridError {
    #[error("--grid {0}: expected KEY=V1,V2,...")]
    Syntax(String),
    #[error("--grid {0}: key given twice")]
    Repeated(String),
    #[error("--grid {0}: a bracket or quote is not closed, or closes nothing")]
    Unbalanced(String),
}

/// One axis of the grid: a parameter and the values it takes.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub key: String,
    pub values: Vec<String>,
}

impl Axis {
    /// Parses `KEY=V1,V2,...`; a value may be a TOML array or string
    /// with commas of its own (`experts=["a","b"],["a","c"]`).
    pub fn parse(spec: &str) -> Result<Axis, GridError> {
        let syntax = || GridError::Syntax(spec.to_string());
        let (key, values) = spec.split_once('=').ok_or_else(syntax)?;
        let values = split_values(values).ok_or_else(|| GridError::Unbalanced(spec.to_string()))?;
        if key.trim().is_empty() || values.iter().any(|v| v.is_empty()) {
            return Err(syntax());
        }
        Ok(Axis {
            key: key.trim().to_string(),
            values,
        })
    }
}

/// `values` split at the commas outside brackets and quotes, each trimmed;
/// `None` if a bracket or quote is left open or closes what is not open.
fn split_values(values: &str) -> Option<Vec<String>> {
    let (mut out, mut start, mut depth) = (Vec::new(), 0, 0usize);
    let mut quote: Option<char> = None;
    let mut escaped = false;
    for (i, ch) in values.char_indices() {
        match (quote, ch) {
            // TOML's basic strings escape with a backslash, literal ones do not.
            (Some('"'), _) if escaped => escaped = false,
            (Some('"'), '\\') => escaped = true,
            (Some(q), _) if ch == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(ch),
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth = depth.checked_sub(1)?,
            (None, ',') if depth == 0 => {
                out.push(values[start..i].trim().to_string());
                start = i + 1;
            }
            (None, _) => {}
        }
    }
    if quote.is_some() || depth > 0 {
        return None;
    }
    out.push(values[start..].trim().to_string());
    Some(out)
}

/// Every combination of the axes' values as `key=value` overrides, the
/// first axis varying slowest; one empty candidate without axes.
pub fn candidates(axes: &[Axis]) -> Result<Vec<Vec<String>>, GridError> {
    for (i, a) in axes.iter().enumerate() {
        if axes[..i].iter().any(|b| b.key == a.key) {
            return Err(GridError::Repeated(a.key.clone()));
        }
    }
    let mut all = vec![Vec::new()];
    for a in axes {
        all = all
            .into_iter()
            .flat_map(|c: Vec<String>| {
                a.values.iter().map(move |v| {
                    let mut c = c.clone();
                    c.push(format!("{}={v}", a.key));
                    c
                })
            })
            .collect();
    }
    Ok(all)
}

/// The candidate of the highest mean of `score[c][s]` over the columns `s`
/// whose sequence (`sequence_of[s]`) is not `held_out` (all of them with
/// `None`); the first on a tie.
pub fn best(score: &[Vec<f64>], sequence_of: &[usize], held_out: Option<usize>) -> usize {
    let mean = |row: &[f64]| {
        let kept: Vec<f64> = (0..row.len())
            .filter(|&s| Some(sequence_of[s]) != held_out)
            .map(|s| row[s])
            .collect();
        kept.iter().sum::<f64>() / kept.len().max(1) as f64
    };
    let mut chosen = 0;
    for (c, row) in score.iter().enumerate().skip(1) {
        if mean(row) > mean(&score[chosen]) {
            chosen = c;
        }
    }
    chosen
}

/// For each column of `score`, the candidate chosen without every column
/// of its sequence (a sequence's strides are held out together, so that no
/// choice is scored on the footage it was made on).
pub fn leave_one_out(score: &[Vec<f64>], sequence_of: &[usize]) -> Vec<usize> {
    sequence_of
        .iter()
        .map(|&s| best(score, sequence_of, Some(s)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_is_every_combination_in_order() {
        let axes = [
            Axis::parse("a=1,2").unwrap(),
            Axis::parse("b = x, y ,z").unwrap(),
        ];
        let c = candidates(&axes).unwrap();
        assert_eq!(c.len(), 6);
        assert_eq!(c[0], ["a=1", "b=x"]);
        assert_eq!(c[1], ["a=1", "b=y"]);
        assert_eq!(c[5], ["a=2", "b=z"]);
        assert_eq!(candidates(&[]).unwrap(), vec![Vec::<String>::new()]);
        assert!(Axis::parse("a").is_err());
        assert!(Axis::parse("a=1,,2").is_err());
        // Arrays and strings keep their own commas.
        let experts = Axis::parse(r#"experts=["a","b"], ['a', "c,d"],x"#).unwrap();
        assert_eq!(experts.values, [r#"["a","b"]"#, r#"['a', "c,d"]"#, "x"]);
        assert_eq!(
            Axis::parse(r#"k="a\",b",c"#).unwrap().values,
            [r#""a\",b""#, "c"]
        );
        for open in [r#"experts=["a","b""#, "a=1],[2", r#"k="a,b"#] {
            assert_eq!(Axis::parse(open), Err(GridError::Unbalanced(open.into())));
        }
        assert_eq!(
            candidates(&[Axis::parse("a=1").unwrap(), Axis::parse("a=2").unwrap()]),
            Err(GridError::Repeated("a".into()))
        );
    }

    #[test]
    fn each_sequence_is_scored_with_the_choice_made_without_it() {
        // Candidate 1 is best overall only because of sequence 0; without
        // sequence 0 candidate 0 wins.
        let score = vec![vec![0.5, 0.6, 0.6], vec![1.0, 0.55, 0.55]];
        let each = [0, 1, 2];
        assert_eq!(best(&score, &each, None), 1);
        assert_eq!(leave_one_out(&score, &each), [0, 1, 1]);
        // A tie goes to the first candidate.
        let tie = vec![vec![0.5, 0.5], vec![0.5, 0.5]];
        assert_eq!(leave_one_out(&tie, &[0, 1]), [0, 0]);
    }

    #[test]
    fn the_strides_of_a_sequence_are_held_out_together() {
        // Columns: sequence 0 at two strides, sequence 1, sequence 2.
        // Candidate 1 wins only on sequence 0: held out without its other
        // stride, each of sequence 0's columns would be scored with the
        // choice that column's twin made.
        let score = vec![vec![0.5, 0.5, 0.6, 0.6], vec![0.65, 1.0, 0.55, 0.55]];
        assert_eq!(leave_one_out(&score, &[0, 0, 1, 2]), [0, 0, 1, 1]);
        assert_eq!(leave_one_out(&score, &[0, 1, 2, 3]), [1, 1, 1, 1]);
    }
}
