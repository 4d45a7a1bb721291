"""Builds the tiny Whisper the asr crate's tests run on, and what the reference implementations give for it.

Run from a scratch environment (never needed to build or test):
    python3 -m venv /tmp/asr-venv && /tmp/asr-venv/bin/pip install torch numpy transformers openai-whisper
    /tmp/asr-venv/bin/python crates/asr/tools/make_tiny.py

The model is Hugging Face's Whisper (transformers' `WhisperForConditionalGeneration`) at d_model 32, two
layers each side, with a byte-level BPE of 320 tokens trained here and Whisper's special tokens after it.
It is first random, then trained for a few hundred steps to say " good morning." (words of the synthetic corpus's
lexicon) for `clip.wav` (two
synthetic "words": harmonic bursts) and nothing for silence, so that decoding has a known answer.

Written to `tests/data/tiny/`: config.json, generation_config.json, tokenizer.json, model.safetensors (the
transformers layout), clip.wav, and expected.safetensors + expected.json:
  features      (80, 320)   WhisperFeatureExtractor of clip.wav, its first 320 frames (cross-checked with
                            whisper.log_mel_spectrogram); features_tail (80): every later frame (silence)
  encoder       (1500, 32)  transformers' encoder output
  logits        (7, V)      transformers' decoder logits for `logits_tokens`
  dtw_cost      (9, 40)     a random cost matrix; expected.json `dtw_path` is whisper.timing.dtw_cpu's path
  expected.json `greedy_tokens` (openai-whisper's DecodingTask at temperature 0, the tokens equal to an argmax
  loop over transformers' logits), `transcribe` (whisper.transcribe with word timestamps, no timestamp
  tokens, no conditioning on previous text, on the weights converted to openai-whisper's model), and
  `language` (detect_language).
"""

import json
import pathlib
import sys
import wave

import numpy as np
import tiktoken
import torch
import whisper
import whisper.decoding
import whisper.timing
from safetensors.torch import save_file
from tokenizers import Tokenizer, decoders, models, pre_tokenizers, trainers
from transformers import WhisperConfig, WhisperFeatureExtractor, WhisperForConditionalGeneration

OUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "tiny"
RATE = 16000
torch.manual_seed(0)
rng = np.random.default_rng(0)

# --- tokenizer: byte-level BPE, then Whisper's specials (two languages, no timestamp tokens) ---------------
CORPUS = [
    "good morning.", "Good morning, people!", "the yellow garden", "a good morning in the garden",
    "my family and the dog", "remember the river?", "good good morning morning", "a beautiful morning",
] * 20
SPECIALS = ["<|endoftext|>", "<|startoftranscript|>", "<|en|>", "<|zh|>", "<|translate|>", "<|transcribe|>",
            "<|startoflm|>", "<|startofprev|>", "<|nospeech|>", "<|notimestamps|>", "<|0.00|>"]
bpe = Tokenizer(models.BPE())
bpe.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False)
bpe.decoder = decoders.ByteLevel()
bpe.train_from_iterator(CORPUS, trainers.BpeTrainer(
    vocab_size=320, initial_alphabet=pre_tokenizers.ByteLevel.alphabet(), special_tokens=[], show_progress=False))
n_bpe = bpe.get_vocab_size()
bpe.add_special_tokens(SPECIALS)
vocab = bpe.get_vocab_size()
ids = {s: bpe.token_to_id(s) for s in SPECIALS}
assert ids["<|endoftext|>"] == n_bpe and ids["<|notimestamps|>"] == vocab - 2
bpe.save(str(OUT / "tokenizer.json"))

# The same vocabulary as tiktoken ranks, for openai-whisper's Tokenizer.
def bytes_to_unicode():
    """GPT-2's byte-level alphabet: printable bytes stand for themselves, the others for 256 + n."""
    keep = [*range(ord("!"), ord("~") + 1), *range(ord("¡"), ord("¬") + 1), *range(ord("®"), ord("ÿ") + 1)]
    extra = [b for b in range(256) if b not in keep]
    return {**{b: chr(b) for b in keep}, **{b: chr(256 + n) for n, b in enumerate(extra)}}


unicode_to_byte = {u: b for b, u in bytes_to_unicode().items()}
ranks = {bytes(unicode_to_byte[c] for c in tok): i for tok, i in bpe.get_vocab().items() if i < n_bpe}
encoding = tiktoken.Encoding(
    name="tiny", pat_str=r"""'s|'t|'re|'ve|'m|'ll|'d| ?\p{L}+| ?\p{N}+| ?[^\s\p{L}\p{N}]+|\s+(?!\S)|\s+""",
    mergeable_ranks=ranks, special_tokens={s: ids[s] for s in SPECIALS})
tokenizer = whisper.tokenizer.Tokenizer(encoding=encoding, num_languages=2, language="en", task="transcribe")
whisper.decoding.get_tokenizer = lambda *a, **k: tokenizer
sys.modules["whisper.transcribe"].get_tokenizer = lambda *a, **k: tokenizer

TEXT = " good morning."
text_tokens = tokenizer.encode(TEXT)
assert bpe.decode(text_tokens) == TEXT, (bpe.decode(text_tokens), text_tokens)

# --- audio: two harmonic bursts in 3 s --------------------------------------------------------------------
t = np.arange(3 * RATE) / RATE
clip = np.zeros_like(t)
for (a, b, f0) in [(0.5, 1.1, 140.0), (1.4, 2.2, 210.0)]:
    env = np.clip(np.minimum(t - a, b - t) / 0.05, 0, 1)
    clip += env * sum(np.sin(2 * np.pi * f0 * k * t) / k for k in range(1, 8)) * 0.2
pcm = np.round(np.clip(clip, -1, 1) * 32767).astype(np.int16)
with wave.open(str(OUT / "clip.wav"), "wb") as w:
    w.setnchannels(1), w.setsampwidth(2), w.setframerate(RATE), w.writeframes(pcm.tobytes())
audio = pcm.astype(np.float32) / 32768.0

fe = WhisperFeatureExtractor(feature_size=80, sampling_rate=RATE, hop_length=160, chunk_length=30, n_fft=400)
features = fe(audio, sampling_rate=RATE, return_tensors="np").input_features[0]  # (80, 3000)
mel_openai = whisper.log_mel_spectrogram(whisper.pad_or_trim(torch.from_numpy(audio))).numpy()
print("feature extractor vs openai log-mel: max |diff|", np.abs(features - mel_openai).max())
silence = fe(np.zeros(RATE, np.float32), sampling_rate=RATE, return_tensors="np").input_features[0]

# --- the model: random, then trained on the two examples ------------------------------------------------------
config = WhisperConfig(
    vocab_size=vocab, num_mel_bins=80, d_model=32, encoder_layers=2, encoder_attention_heads=2,
    decoder_layers=2, decoder_attention_heads=2, encoder_ffn_dim=128, decoder_ffn_dim=128,
    max_source_positions=1500, max_target_positions=448, pad_token_id=ids["<|endoftext|>"],
    bos_token_id=ids["<|endoftext|>"], eos_token_id=ids["<|endoftext|>"],
    decoder_start_token_id=ids["<|startoftranscript|>"], begin_suppress_tokens=None, suppress_tokens=None)
model = WhisperForConditionalGeneration(config).float()
prompt = [*tokenizer.sot_sequence, tokenizer.no_timestamps]
examples = [(features, prompt + text_tokens + [tokenizer.eot]), (silence, prompt + [tokenizer.eot])]
opt = torch.optim.Adam(model.parameters(), lr=3e-3)
for step in range(400):
    loss = 0.0
    for feats, seq in examples:
        seq = torch.tensor([seq])
        logits = model(input_features=torch.from_numpy(feats)[None], decoder_input_ids=seq[:, :-1]).logits
        loss = loss + torch.nn.functional.cross_entropy(logits[0], seq[0, 1:])
    opt.zero_grad(), loss.backward(), opt.step()
print("training loss", float(loss))
model.eval()
save_file({k: v.contiguous() for k, v in model.state_dict().items() if k != "proj_out.weight"},
          str(OUT / "model.safetensors"), metadata={"format": "pt"})
config.save_pretrained(OUT)
suppress = sorted(set(tokenizer.non_speech_tokens))
gen = {"decoder_start_token_id": tokenizer.sot, "eos_token_id": tokenizer.eot, "pad_token_id": tokenizer.eot,
       "no_timestamps_token_id": tokenizer.no_timestamps, "is_multilingual": True,
       "lang_to_id": {"<|en|>": ids["<|en|>"], "<|zh|>": ids["<|zh|>"]},
       "task_to_id": {"transcribe": ids["<|transcribe|>"], "translate": ids["<|translate|>"]},
       "suppress_tokens": suppress, "begin_suppress_tokens": tokenizer.encode(" ") + [tokenizer.eot],
       "alignment_heads": [[1, 0], [1, 1]], "max_length": 448}
(OUT / "generation_config.json").write_text(json.dumps(gen, indent=2) + "\n")

# --- transformers' numerics ----------------------------------------------------------------------------------
with torch.no_grad():
    x = torch.from_numpy(features)[None]
    encoder = model.model.encoder(x).last_hidden_state[0]
    logits_tokens = prompt + [int(v) for v in rng.integers(0, n_bpe, 3)]
    logits = model(input_features=x, decoder_input_ids=torch.tensor([logits_tokens])).logits[0]
    # Greedy as openai-whisper's decoder does it: suppressions, then argmax.
    seq = list(prompt)
    while len(seq) < 448 // 2 + len(prompt):
        step_logits = model(input_features=x, decoder_input_ids=torch.tensor([seq])).logits[0, -1].clone()
        step_logits[suppress + [ids[s] for s in SPECIALS if s not in ("<|endoftext|>",)]] = -np.inf
        if len(seq) == len(prompt):
            step_logits[gen["begin_suppress_tokens"]] = -np.inf
        nxt = int(step_logits.argmax())
        seq.append(nxt)
        if nxt == tokenizer.eot:
            break
hf_greedy = seq[len(prompt):]

# --- openai-whisper on the same weights -----------------------------------------------------------------------
NAMES = [("model.encoder.layers", "encoder.blocks"), ("model.decoder.layers", "decoder.blocks"),
         ("model.encoder.layer_norm", "encoder.ln_post"), ("model.decoder.layer_norm", "decoder.ln"),
         ("model.encoder.", "encoder."), ("model.decoder.", "decoder."), ("embed_tokens", "token_embedding"),
         ("encoder.embed_positions.weight", "encoder.positional_embedding"),
         ("decoder.embed_positions.weight", "decoder.positional_embedding"),
         ("self_attn_layer_norm", "attn_ln"), ("encoder_attn_layer_norm", "cross_attn_ln"),
         ("final_layer_norm", "mlp_ln"), ("self_attn.", "attn."), ("encoder_attn.", "cross_attn."),
         ("q_proj", "query"), ("k_proj", "key"), ("v_proj", "value"), ("out_proj", "out"),
         ("fc1", "mlp.0"), ("fc2", "mlp.2")]
state = {}
for k, v in model.state_dict().items():
    if k == "proj_out.weight":
        continue
    for a, b in NAMES:
        k = k.replace(a, b)
    state[k] = v
dims = whisper.model.ModelDimensions(n_mels=80, n_audio_ctx=1500, n_audio_state=32, n_audio_head=2,
                                     n_audio_layer=2, n_vocab=vocab, n_text_ctx=448, n_text_state=32,
                                     n_text_head=2, n_text_layer=2)
ow = whisper.model.Whisper(dims)
ow.load_state_dict(state)
ow.eval()
mel = torch.from_numpy(mel_openai)
with torch.no_grad():
    print("openai vs transformers encoder: max |diff|",
          float((ow.encoder(torch.from_numpy(features)[None])[0] - encoder).abs().max()))
    _, lang_probs = ow.detect_language(torch.from_numpy(features)[None], tokenizer)
language = max(lang_probs[0], key=lang_probs[0].get)
result = whisper.decoding.decode(ow, torch.from_numpy(features), whisper.DecodingOptions(
    language="en", without_timestamps=True, temperature=0.0, fp16=False))
assert result.tokens + [tokenizer.eot] == hf_greedy, (result.tokens, hf_greedy)
print("greedy:", repr(result.text), result.tokens)
transcribed = whisper.transcribe(ow, audio, language="en", word_timestamps=True, without_timestamps=True,
                                 condition_on_previous_text=False, fp16=False, verbose=None)
print("transcribe:", json.dumps(transcribed["segments"]))

dtw_cost = rng.standard_normal((9, 40)).astype(np.float32)
text_idx, time_idx = whisper.timing.dtw_cpu(dtw_cost.astype(np.float64))

save_file({"features": torch.from_numpy(np.ascontiguousarray(features[:, :320])),
           "features_tail": torch.from_numpy(np.ascontiguousarray(features[:, -1])), "encoder": encoder.contiguous(),
           "logits": logits.contiguous(), "dtw_cost": torch.from_numpy(dtw_cost)},
          str(OUT / "expected.safetensors"))
(OUT / "expected.json").write_text(json.dumps({
    "logits_tokens": logits_tokens, "greedy_tokens": result.tokens, "text": result.text,
    "language": language, "transcribe": transcribed,
    "dtw_path": [[int(a), int(b)] for a, b in zip(text_idx, time_idx)],
}, indent=1) + "\n")
