//! Token entropy of a response, from the log-probabilities an
//! OpenAI-compatible server returns with `logprobs: true, top_logprobs: k`
//! (`choices[0].logprobs.content`: one entry per generated token, each with
//! its `top_logprobs`, the k most likely tokens at that position).
//!
//! Only the top k of the vocabulary are known, so the entropy is
//! approximated: the k alternatives are kept as they are and the
//! probability they leave over, `r = 1 - sum p_i`, counts as one more
//! outcome: `H = -sum p_i ln p_i - r ln r` (nats). Merging the tail into one
//! outcome can only lower the entropy, so this is a lower bound of the
//! full-vocabulary entropy; the gap is the tail's own spread, at most
//! `r ln(V - k)` for a vocabulary of V tokens, and 0 when the top k hold
//! all the mass. Renormalising over the top k instead would drop that mass
//! and cap every token at `ln k` however spread the tail is; the leftover
//! outcome keeps the estimate a bound by construction (grouping outcomes
//! never raises entropy), whatever the tail looks like. A model's logprobs
//! never cause an error: anything malformed means "no entropy for this
//! response".

use serde_json::Value;

/// The summed token entropy of one response and its token count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResponseEntropy {
    /// Sum over the response's tokens of their entropy, nats.
    pub sum: f64,
    /// Generated tokens that had logprobs (all of the response's).
    pub tokens: u64,
}

impl ResponseEntropy {
    /// Mean entropy per token, nats.
    pub fn mean(&self) -> f64 {
        self.sum / self.tokens as f64
    }
}

/// The entropy of the response in `choice` (a `choices[i]` object), or
/// `None` when it carries no usable logprobs: none sent (a server that
/// ignores the request), no tokens, a token without alternatives, or a value
/// that is not a log-probability.
pub fn response_entropy(choice: &Value) -> Option<ResponseEntropy> {
    let tokens = choice.get("logprobs")?.get("content")?.as_array()?;
    if tokens.is_empty() {
        return None;
    }
    let mut sum = 0.0;
    for token in tokens {
        sum += token_entropy(token.get("top_logprobs")?.as_array()?)?;
    }
    Some(ResponseEntropy {
        sum,
        tokens: tokens.len() as u64,
    })
}

/// The entropy at one position from its top alternatives, the leftover
/// mass as one more outcome (see the module docs).
pub fn token_entropy(top: &[Value]) -> Option<f64> {
    if top.is_empty() {
        return None;
    }
    let (mut h, mut mass) = (0.0_f64, 0.0_f64);
    for alt in top {
        let lp = alt.get("logprob")?.as_f64()?;
        if lp.is_nan() || lp > 1e-6 {
            return None;
        }
        // rounding may give a certain token a logprob a hair above 0
        let lp = lp.min(0.0);
        let p = lp.exp();
        if p > 0.0 {
            h -= p * lp;
        }
        mass += p;
    }
    // the alternatives' rounding can push their sum past 1
    let rest = (1.0 - mass).max(0.0);
    if rest > 0.0 {
        h -= rest * rest.ln();
    }
    Some(h)
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    fn alts(ps: &[f64]) -> Vec<Value> {
        ps.iter().map(|p| json!({"token": "x", "logprob": p.ln()})).collect()
    }

    #[test]
    fn the_leftover_mass_is_one_more_outcome() {
        // 0.5, 0.25 and 0.25 left over: 1.5 ln 2, by hand
        let h = token_entropy(&alts(&[0.5, 0.25])).unwrap();
        assert!((h - 1.5 * 2f64.ln()).abs() < 1e-12, "{h}");
        // the whole mass in the top k: the exact entropy, ln 4 for 4 equal
        let h = token_entropy(&alts(&[0.25; 4])).unwrap();
        assert!((h - 4f64.ln()).abs() < 1e-12, "{h}");
        // a certain token: 0
        assert_eq!(token_entropy(&alts(&[1.0])).unwrap(), 0.0);
        // a lower bound: the true distribution 0.5, 0.1 x 5 has entropy
        // 0.5 ln 2 + 0.5 ln 10; its top 2 give 0.5 ln 2 + 0.1 ln 10 + 0.4 ln 2.5
        let h = token_entropy(&alts(&[0.5, 0.1])).unwrap();
        let full = 0.5 * 2f64.ln() + 0.5 * 10f64.ln();
        assert!(h < full && (h - (0.5 * 2f64.ln() + 0.1 * 10f64.ln() + 0.4 * 2.5f64.ln())).abs() < 1e-12);
    }

    #[test]
    fn a_response_sums_its_tokens_and_bad_logprobs_give_none() {
        let choice = json!({"logprobs": {"content": [
            {"token": "a", "logprob": -0.1, "top_logprobs": alts(&[0.5, 0.25])},
            {"token": "b", "logprob": 0.0, "top_logprobs": alts(&[1.0])},
        ]}});
        let e = response_entropy(&choice).unwrap();
        assert_eq!(e.tokens, 2);
        assert!((e.mean() - 0.75 * 2f64.ln()).abs() < 1e-12);
        for bad in [
            json!({}),
            json!({"logprobs": null}),
            json!({"logprobs": {"content": []}}),
            json!({"logprobs": {"content": [{"token": "a", "logprob": -1.0}]}}),
            json!({"logprobs": {"content": [{"token": "a", "top_logprobs": []}]}}),
            json!({"logprobs": {"content": [{"top_logprobs": [{"logprob": "high"}]}]}}),
            json!({"logprobs": {"content": [{"top_logprobs": [{"logprob": 0.5}]}]}}),
        ] {
            assert_eq!(response_entropy(&bad), None, "{bad}");
        }
        // vLLM's stand-in for minus infinity adds nothing
        let choice = json!({"logprobs": {"content": [{"top_logprobs": [
            {"logprob": 0.0}, {"logprob": -9999.0}
        ]}]}});
        assert_eq!(response_entropy(&choice).unwrap().sum, 0.0);
    }
}
