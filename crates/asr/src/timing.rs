//! Word timings from cross-attention, as openai-whisper's `word_timestamps` (its `timing.py`): the
//! alignment heads' attention over the window's frames, normalised per frame across tokens, median
//! filtered along time (width 7), averaged over heads; dynamic time warping of the negated matrix from
//! the first text token to the end; each token starts where the path first reaches its row, each word
//! spans its tokens. Then openai-whisper's clean-up: punctuation joins its word, and words after a
//! sentence end or a pause may be no longer than twice the median word.

use crate::tokenizer::Tokenizer;
use audio::layers::{softmax, Mat};

/// Encoder positions per second (50: the features' 100 halved by the stem).
pub const TOKENS_PER_S: f64 = 50.0;
const MEDIAN_WIDTH: usize = 7;
const PREPENDED: &str = "\"'“¿([{-";
const APPENDED: &str = "\"'.。,，!！?？:：”)]}、";
const PUNCTUATION: &str = "!\"#$%&'()*+,-./:;<=>?@[\\]^_`{|}~";

/// A word, its tokens, its span in seconds from the window's start, and its tokens' mean probability.
#[derive(Debug, Clone, PartialEq)]
pub struct WordTiming {
    pub word: String,
    pub tokens: Vec<u32>,
    pub start_s: f64,
    pub end_s: f64,
    pub probability: f64,
}

/// The monotonic path of least total cost through `cost` (`rows × cols`, row-major) from (0, 0) to the
/// last cell: the row and column of each step. Exactly openai-whisper's `dtw_cpu`: running costs kept
/// in f32, ties going to the horizontal move, then the vertical. Where NaN costs (a window of one
/// frame) leave the matrix, the path walks its border and steps carry index −1, as openai-whisper's do.
pub fn dtw(cost: &[f64], rows: usize, cols: usize) -> (Vec<isize>, Vec<isize>) {
    let w = cols + 1;
    let mut acc = vec![f32::INFINITY; (rows + 1) * w];
    let mut trace = vec![u8::MAX; (rows + 1) * w];
    acc[0] = 0.0;
    for j in 1..=cols {
        for i in 1..=rows {
            let (c0, c1, c2) = (acc[(i - 1) * w + j - 1], acc[(i - 1) * w + j], acc[i * w + j - 1]);
            let (c, t) = if c0 < c1 && c0 < c2 {
                (c0, 0)
            } else if c1 < c0 && c1 < c2 {
                (c1, 1)
            } else {
                (c2, 2)
            };
            acc[i * w + j] = (cost[(i - 1) * cols + j - 1] + c as f64) as f32;
            trace[i * w + j] = t;
        }
    }
    trace[..w].fill(2);
    (0..=rows).for_each(|i| trace[i * w] = 1);
    let (mut i, mut j) = (rows, cols);
    let mut path = Vec::with_capacity(rows + cols);
    while i > 0 || j > 0 {
        path.push((i as isize - 1, j as isize - 1));
        match trace[i * w + j] {
            0 => (i, j) = (i - 1, j - 1),
            1 => i -= 1,
            _ => j -= 1,
        }
    }
    path.reverse();
    path.into_iter().unzip()
}

/// openai-whisper's `median_filter` along each row of `x` (`rows × cols`): reflect padding of
/// `width / 2`, the median of each window; rows no longer than the padding are left alone.
pub fn median_filter(x: &mut [f32], cols: usize, width: usize) {
    let pad = width / 2;
    if cols <= pad {
        return;
    }
    let mut window = vec![0f32; width];
    for row in x.chunks_exact_mut(cols) {
        let src = row.to_vec();
        let at = |j: isize| {
            let j = j.unsigned_abs();
            src[if j >= cols { 2 * (cols - 1) - j } else { j }]
        };
        for (c, out) in row.iter_mut().enumerate() {
            for (k, w) in window.iter_mut().enumerate() {
                *w = at(c as isize + k as isize - pad as isize);
            }
            window.sort_by(f32::total_cmp);
            *out = window[pad];
        }
    }
}

/// The alignment matrix: per head (`qk`, each `tokens × positions`, logits before the softmax), the
/// softmax over the first `frames` positions, standardised per position across tokens, median filtered;
/// then the mean over heads, `tokens × frames`.
pub fn alignment_matrix(qk: &[Mat], frames: usize) -> Mat {
    let tokens = qk.first().map_or(0, |m| m.rows);
    let mut mean = Mat::zeros(tokens, frames);
    for head in qk {
        let mut w: Vec<f32> = (0..tokens).flat_map(|r| head.row(r)[..frames].to_vec()).collect();
        w.chunks_exact_mut(frames.max(1)).for_each(softmax);
        for f in 0..frames {
            let n = tokens as f32;
            let mu = (0..tokens).map(|r| w[r * frames + f]).sum::<f32>() / n;
            let var = (0..tokens).map(|r| (w[r * frames + f] - mu).powi(2)).sum::<f32>() / n;
            let sd = var.sqrt();
            (0..tokens).for_each(|r| w[r * frames + f] = (w[r * frames + f] - mu) / sd);
        }
        median_filter(&mut w, frames, MEDIAN_WIDTH);
        mean.data.iter_mut().zip(&w).for_each(|(m, v)| *m += v);
    }
    mean.data.iter_mut().for_each(|m| *m /= qk.len() as f32);
    mean
}

/// openai-whisper's `find_alignment` after the forward pass. `matrix` is [`alignment_matrix`] of the
/// sequence `prompt, <|notimestamps|>, text_tokens, <|endoftext|>` with the prompt's rows and the last
/// row already dropped (`text_tokens.len() + 1` rows); `probs` the text tokens' probabilities.
pub fn find_alignment(
    tokenizer: &Tokenizer,
    matrix: &Mat,
    text_tokens: &[u32],
    probs: &[f64],
    language: &str,
) -> Vec<WordTiming> {
    if text_tokens.is_empty() {
        return Vec::new();
    }
    let cost: Vec<f64> = matrix.data.iter().map(|&v| -(v as f64)).collect();
    let (rows, times) = dtw(&cost, matrix.rows, matrix.cols);
    let mut all = text_tokens.to_vec();
    all.push(tokenizer.specials.eot);
    let (words, word_tokens) = split_to_word_tokens(tokenizer, &all, language);
    if word_tokens.len() <= 1 {
        return Vec::new();
    }
    let mut bounds = vec![0usize];
    for t in &word_tokens[..word_tokens.len() - 1] {
        bounds.push(bounds.last().unwrap() + t.len());
    }
    let jump_times: Vec<f64> = (0..rows.len())
        .filter(|&k| k == 0 || rows[k] != rows[k - 1])
        .map(|k| times[k] as f64 / TOKENS_PER_S)
        .collect();
    words
        .into_iter()
        .zip(word_tokens)
        .zip(bounds.windows(2))
        .map(|((word, tokens), b)| WordTiming {
            word,
            tokens,
            start_s: jump_times[b[0]],
            end_s: jump_times[b[1]],
            probability: probs[b[0]..b[1]].iter().sum::<f64>() / (b[1] - b[0]) as f64,
        })
        .collect()
}

/// Words and their tokens: at every space, punctuation mark or special token (at every character for
/// languages written without spaces), never inside a character's bytes.
pub fn split_to_word_tokens(
    tokenizer: &Tokenizer,
    tokens: &[u32],
    language: &str,
) -> (Vec<String>, Vec<Vec<u32>>) {
    let (subwords, pieces) = split_on_unicode(tokenizer, tokens);
    if matches!(language, "zh" | "ja" | "th" | "lo" | "my" | "yue") {
        return (subwords, pieces);
    }
    let (mut words, mut word_tokens): (Vec<String>, Vec<Vec<u32>>) = (Vec::new(), Vec::new());
    for (sub, toks) in subwords.into_iter().zip(pieces) {
        let special = toks[0] >= tokenizer.specials.eot;
        let starts = special || sub.starts_with(' ') || PUNCTUATION.contains(sub.trim()) || words.is_empty();
        if starts {
            words.push(sub);
            word_tokens.push(toks);
        } else {
            words.last_mut().unwrap().push_str(&sub);
            word_tokens.last_mut().unwrap().extend(toks);
        }
    }
    (words, word_tokens)
}

/// Groups of tokens that decode to whole characters (openai-whisper's `split_tokens_on_unicode`).
fn split_on_unicode(tokenizer: &Tokenizer, tokens: &[u32]) -> (Vec<String>, Vec<Vec<u32>>) {
    const REPLACEMENT: char = '\u{fffd}';
    let full: Vec<char> = String::from_utf8_lossy(&tokenizer.bytes(tokens)).chars().collect();
    let (mut words, mut groups, mut current, mut offset) = (Vec::new(), Vec::new(), Vec::new(), 0usize);
    for &t in tokens {
        current.push(t);
        let decoded = String::from_utf8_lossy(&tokenizer.bytes(&current)).into_owned();
        let chars: Vec<char> = decoded.chars().collect();
        let complete = match chars.iter().position(|&c| c == REPLACEMENT) {
            None => true,
            Some(at) => full.get(offset + at) == Some(&REPLACEMENT),
        };
        if complete {
            offset += chars.len();
            words.push(decoded);
            groups.push(std::mem::take(&mut current));
        }
    }
    (words, groups)
}

/// openai-whisper's `merge_punctuations`: opening marks join the following word, closing marks the
/// preceding one (the merged-away entries keep no word and no tokens).
pub fn merge_punctuations(words: &mut [WordTiming]) {
    if words.len() < 2 {
        return;
    }
    let (mut i, mut j) = (words.len() as isize - 2, words.len() - 1);
    while i >= 0 {
        let iu = i as usize;
        if words[iu].word.starts_with(' ') && PREPENDED.contains(words[iu].word.trim()) {
            let (prev_word, prev_tokens) =
                (std::mem::take(&mut words[iu].word), std::mem::take(&mut words[iu].tokens));
            words[j].word = prev_word + &words[j].word;
            words[j].tokens.splice(0..0, prev_tokens);
        } else {
            j = iu;
        }
        i -= 1;
    }
    let (mut i, mut j) = (0, 1);
    while j < words.len() {
        if !words[i].word.ends_with(' ') && APPENDED.contains(words[j].word.as_str()) {
            let (word, tokens) = (std::mem::take(&mut words[j].word), std::mem::take(&mut words[j].tokens));
            words[i].word.push_str(&word);
            words[i].tokens.extend(tokens);
        } else {
            i = j;
        }
        j += 1;
    }
}

/// One segment's words with openai-whisper's `add_word_timestamps` clean-up, in seconds of the audio:
/// `alignment` from [`find_alignment`], the segment spanning `segment_s` from `offset_s`, the last
/// speech before it ending at `last_speech_s`. Returns the words and the segment's adjusted span.
pub fn segment_words(
    mut alignment: Vec<WordTiming>,
    offset_s: f64,
    segment_s: (f64, f64),
    last_speech_s: f64,
) -> (Vec<WordTiming>, (f64, f64)) {
    let mut durations: Vec<f64> =
        alignment.iter().map(|w| w.end_s - w.start_s).filter(|&d| d != 0.0).collect();
    durations.sort_by(f64::total_cmp);
    let median = match durations.len() {
        0 => 0.0,
        n if n % 2 == 1 => durations[n / 2],
        n => (durations[n / 2 - 1] + durations[n / 2]) / 2.0,
    }
    .min(0.7);
    let max = 2.0 * median;
    if !durations.is_empty() {
        const SENTENCE_END: &str = ".。!！?？";
        for i in 1..alignment.len() {
            if alignment[i].end_s - alignment[i].start_s > max {
                if SENTENCE_END.contains(alignment[i].word.as_str()) {
                    alignment[i].end_s = alignment[i].start_s + max;
                } else if SENTENCE_END.contains(alignment[i - 1].word.as_str()) {
                    alignment[i].start_s = alignment[i].end_s - max;
                }
            }
        }
    }
    merge_punctuations(&mut alignment);
    let round = |s: f64| (s * 100.0).round_ties_even() / 100.0;
    let mut words: Vec<WordTiming> = alignment
        .into_iter()
        .filter(|w| !w.word.is_empty())
        .map(|w| WordTiming { start_s: round(offset_s + w.start_s), end_s: round(offset_s + w.end_s), ..w })
        .collect();
    let (mut start, mut end) = segment_s;
    if words.is_empty() {
        return (words, (start, end));
    }
    let n = words.len();
    if words[0].end_s - last_speech_s > 4.0 * median
        && (words[0].end_s - words[0].start_s > max
            || (n > 1 && words[1].end_s - words[0].start_s > 2.0 * max))
    {
        if n > 1 && words[1].end_s - words[1].start_s > max {
            let boundary = (words[1].end_s / 2.0).max(words[1].end_s - max);
            words[0].end_s = boundary;
            words[1].start_s = boundary;
        }
        words[0].start_s = (words[0].end_s - max).max(0.0);
    }
    if start < words[0].end_s && start - 0.5 > words[0].start_s {
        words[0].start_s = (words[0].end_s - median).min(start).max(0.0);
    } else {
        start = words[0].start_s;
    }
    if end > words[n - 1].start_s && end + 0.5 < words[n - 1].end_s {
        words[n - 1].end_s = (words[n - 1].start_s + median).max(end);
    } else {
        end = words[n - 1].end_s;
    }
    (words, (start, end))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dtw_follows_the_cheap_diagonal() {
        // A 3 × 4 cost with a cheap path 0,0 → 1,1 → 1,2 → 2,3.
        let cost = [0.0, 9.0, 9.0, 9.0, 9.0, 0.0, 0.0, 9.0, 9.0, 9.0, 9.0, 0.0];
        let (rows, cols) = dtw(&cost, 3, 4);
        assert_eq!(rows, vec![0, 1, 1, 2]);
        assert_eq!(cols, vec![0, 1, 2, 3]);
    }

    #[test]
    fn the_median_filter_reflects_at_the_edges() {
        let mut x = vec![5.0, 1.0, 4.0, 2.0, 3.0];
        median_filter(&mut x, 5, 3);
        // Padded: 1 5 1 4 2 3 2.
        assert_eq!(x, vec![1.0, 4.0, 2.0, 3.0, 2.0]);
        let mut short = vec![1.0, 9.0];
        median_filter(&mut short, 2, 7);
        assert_eq!(short, vec![1.0, 9.0]);
    }

    fn timing(word: &str, start_s: f64, end_s: f64) -> WordTiming {
        WordTiming { word: word.into(), tokens: vec![0], start_s, end_s, probability: 1.0 }
    }

    #[test]
    fn punctuation_joins_its_word() {
        let mut w = vec![
            timing(" \"", 0.0, 0.1),
            timing(" hello", 0.1, 0.5),
            timing(",", 0.5, 0.6),
            timing(" you", 0.6, 1.0),
        ];
        merge_punctuations(&mut w);
        let words: Vec<&str> = w.iter().map(|w| w.word.as_str()).collect();
        assert_eq!(words, vec!["", " \" hello,", "", " you"]);
        assert_eq!(w[1].tokens.len(), 3);
    }
}
