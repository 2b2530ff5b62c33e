#!/usr/bin/env python3
"""Writes reward-tests/golden.jsonl, the golden reward vectors (docs/rewards.md).

Every expected accuracy and format below is worked out by hand from the
rules; only `overall` is derived, as (1 - w) * accuracy + w * format. The
random-mode draws are computed here from the documented hash (FNV-1a 64 +
SplitMix64 finaliser), independently of both scorers. Run it after changing
a case:  python3 reward-tests/build_golden.py
"""

import json
import struct
from pathlib import Path

OUT = Path(__file__).with_name("golden.jsonl")


def sel(candidates, distances, task="frontier_select", **extra):
    return json.dumps({"v": 1, "task": task, "candidates": candidates, "distances": distances, **extra})


def conf(pixel_count, image_pixels=10_000, **thresholds):
    return json.dumps(
        {"v": 1, "task": "object_confirm", "pixel_count": pixel_count, "image_pixels": image_pixels, **thresholds}
    )


def flag(task, value):
    field = {"floor_switch": "should_switch", "stagnation_ban": "should_ban"}[task]
    return json.dumps({"v": 1, "task": task, field: value})


def fmt(answer, think="The kitchen is left; marker 1 leads there."):
    """An exactly formatted response."""
    return f"<think>{think}</think><answer>{answer}</answer>"


def draw(response, task, candidates, distances):
    data = bytearray(response.encode()) + b"\xff" + task.encode() + b"\xff"
    for c in candidates:
        data += struct.pack("<I", c)
    for d in distances:
        data += b"\xff" * 8 if d is None else struct.pack("<d", float(d))
    h, mask = 0xCBF29CE484222325, (1 << 64) - 1
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & mask
    h = ((h ^ (h >> 30)) * 0xBF58476D1CE4E5B9) & mask
    h = ((h ^ (h >> 27)) * 0x94D049BB133111EB) & mask
    h ^= h >> 31
    return (h >> 11) / 2.0**53


cases = []


def case(name, response, ground_truth, accuracy, format_, config=None):
    w = (config or {}).get("format_weight", 0.1)
    c = {"name": name, "response": response, "ground_truth": ground_truth}
    if config:
        c["config"] = config
    c["expected"] = {"overall": (1 - w) * accuracy + w * format_, "accuracy": accuracy, "format": format_}
    cases.append(c)


def error(name, ground_truth, field, response=None):
    cases.append(
        {
            "name": name,
            "response": fmt("1") if response is None else response,
            "ground_truth": ground_truth,
            "expected_error": {"field": field},
        }
    )


# ---- selection, soft reward. d = 2, 4, 10, unreachable: r = 1, 0.75, 0, 0; mean 0.4375.
D4 = sel([1, 2, 3, 4], [2.0, 4.0, 10.0, None])
case("soft_nearest_scores_1", fmt("1"), D4, 1.0, 1.0)
case("soft_between_is_linear", fmt("2"), D4, 0.75, 1.0)
case("soft_farthest_finite_scores_0", fmt("3"), D4, 0.0, 1.0)
case("soft_unreachable_null_scores_0", fmt("4"), D4, 0.0, 1.0)
case("soft_answer_0_scores_mean", fmt("0"), D4, 0.4375, 1.0)
case("soft_out_of_range_marker_scores_mean", fmt("7"), D4, 0.4375, 1.0)
case("soft_negative_marker_scores_mean", fmt("-1"), D4, 0.4375, 1.0)
case("soft_huge_number_scores_mean", fmt("9" * 40), D4, 0.4375, 1.0)
case("soft_leading_zeros", fmt("002"), D4, 0.75, 1.0)
# Non-consecutive marker ids 3, 5, 8 at 1, 3, 5 m: r = 1, 0.5, 0; mean 0.5.
IDS = sel([3, 5, 8], [1, 3, 5])
case("ids_pick_by_marker_id", fmt("5"), IDS, 0.5, 1.0)
case("ids_integer_distances", fmt("3"), IDS, 1.0, 1.0)
case("ids_number_in_1_to_n_but_not_a_candidate_scores_mean", fmt("2"), IDS, 0.5, 1.0)
case("equal_distances_every_candidate_1", fmt("2"), sel([1, 2, 3], [3.0, 3.0, 3.0]), 1.0, 1.0)
case("equal_distances_answer_0_is_1", fmt("0"), sel([1, 2, 3], [3.0, 3.0, 3.0]), 1.0, 1.0)
case("equal_finite_with_null_unreachable_0", fmt("2"), sel([1, 2, 3], [3.0, None, 3.0]), 0.0, 1.0)
case("equal_finite_with_null_mean", fmt("0"), sel([1, 2, 3], [3.0, None, 3.0]), 2.0 / 3.0, 1.0)
case("one_candidate_scores_1", fmt("1"), sel([1], [2.5]), 1.0, 1.0)
case("one_candidate_answer_0_scores_1", fmt("0"), sel([1], [2.5]), 1.0, 1.0)
case("one_unreachable_candidate_scores_0", fmt("1"), sel([1], [None]), 0.0, 1.0)
case("all_unreachable_pick_scores_0", fmt("1"), sel([1, 2], [None, None]), 0.0, 1.0)
case("all_unreachable_answer_0_scores_0", fmt("0"), sel([1, 2], [None, None]), 0.0, 1.0)
case("zero_distance_is_nearest", fmt("2"), sel([1, 2, 3], [0.0, 5.0, 10.0]), 0.5, 1.0)
case("stair_select_soft", fmt("2"), sel([1, 2], [1.0, 3.0], task="stair_select"), 0.0, 1.0)
case("stair_select_answer_0", fmt("0"), sel([1, 2], [1.0, 3.0], task="stair_select"), 0.5, 1.0)
case("goal_name_is_informational", fmt("1"), sel([1, 2], [1.0, 3.0], goal="bed"), 1.0, 1.0)

# ---- selection, binary mode. d = 2, 2, 5: minima 1 and 2.
BIN = {"selection_mode": "binary"}
B3 = sel([1, 2, 3], [2.0, 2.0, 5.0])
case("binary_minimum_scores_1", fmt("1"), B3, 1.0, 1.0, BIN)
case("binary_tied_minimum_scores_1", fmt("2"), B3, 1.0, 1.0, BIN)
case("binary_other_scores_0", fmt("3"), B3, 0.0, 1.0, BIN)
case("binary_answer_0_scores_mean", fmt("0"), B3, 2.0 / 3.0, 1.0, BIN)
case("binary_unreachable_scores_0", fmt("2"), sel([1, 2], [2.0, None]), 0.0, 1.0, BIN)

# ---- selection, random mode: a reproducible draw for any readable number.
RND = {"selection_mode": "random"}
for name, answer in [("random_pick_uses_draw", "2"), ("random_answer_0_uses_draw", "0")]:
    r = fmt(answer)
    case(name, r, D4, draw(r, "frontier_select", [1, 2, 3, 4], [2.0, 4.0, 10.0, None]), 1.0, RND)
r = fmt("1")
case("random_stair_select_uses_draw", r, sel([1, 2], [1.0, 3.0], task="stair_select"),
     draw(r, "stair_select", [1, 2], [1.0, 3.0]), 1.0, RND)
case("random_unreadable_scores_0", fmt("left"), D4, 0.0, 1.0, RND)
case("random_mode_leaves_confirm_alone", fmt("True"), conf(500), 1.0, 1.0, RND)

# ---- lenient reading of the answer text (D4: marker 2 is 0.75).
case("reads_marker_3_dot", fmt("Marker 2."), D4, 0.75, 1.0)
case("reads_markdown_bold", fmt("**2**"), D4, 0.75, 1.0)
case("reads_spaces_inside_answer", "<think>x</think><answer> 2 </answer>", D4, 0.75, 1.0)
case("reads_final_answer_marker_hash", fmt("Final answer: Marker #2"), D4, 0.75, 1.0)
case("reads_cjk_full_stop", fmt("2\u3002"), D4, 0.75, 1.0)
case("reads_newlines_in_answer", fmt("\n\nMarker 2\n"), D4, 0.75, 1.0)
case("two_numbers_unreadable", fmt("2 or 3"), D4, 0.0, 1.0)
case("prose_unreadable", fmt("I choose marker 2"), D4, 0.0, 1.0)
case("decimal_unreadable", fmt("2.5"), D4, 0.0, 1.0)
case("fullwidth_digit_unreadable", fmt("\uff12"), D4, 0.0, 1.0)
case("word_for_selection_unreadable", fmt("yes"), D4, 0.0, 1.0)
case("empty_answer_block_unreadable", "<think>x</think><answer></answer>", D4, 0.0, 1.0)

# ---- format and where the answer is read from.
case("qwen_spacing_in_tags", "< think >x< /think >\n< answer >2< / answer >", D4, 0.75, 1.0)
case("tags_are_case_insensitive", "<THINK>x</THINK><Answer>2</ANSWER>", D4, 0.75, 1.0)
case("whitespace_around_and_between_blocks", " \n<think>x</think>\n\n\t<answer>1</answer>\n ", D4, 1.0, 1.0)
case("empty_think_block_is_format_1", "<think></think><answer>1</answer>", D4, 1.0, 1.0)
case("bare_number_no_tags", "2", D4, 0.75, 0.0)
case("bare_marker_no_tags", "Marker 1.", D4, 1.0, 0.0)
case("answer_after_think_without_tags", "<think>x</think> 2", D4, 0.75, 0.0)
case("truncated_answer_block", "<think>x</think><answer>2", D4, 0.75, 0.0)
case("missing_think_block", "<answer>1</answer>", D4, 1.0, 0.0)
case("several_answer_blocks_use_last", "<think>x</think><answer>3</answer><answer>1</answer>", D4, 1.0, 0.0)
case("several_answer_blocks_last_unreadable", "<think>x</think><answer>1</answer><answer>?</answer>", D4, 0.0, 0.0)
case("two_think_blocks", "<think>a</think><think>b</think><answer>1</answer>", D4, 1.0, 0.0)
case("text_before_think", "Sure! <think>x</think><answer>1</answer>", D4, 1.0, 0.0)
case("text_between_blocks", "<think>x</think> so: <answer>1</answer>", D4, 1.0, 0.0)
case("text_after_answer", "<think>x</think><answer>1</answer> Done.", D4, 1.0, 0.0)
case("answer_before_think", "<answer>1</answer><think>x</think>", D4, 1.0, 0.0)
case("nested_think_tags", "<think><think>x</think></think><answer>1</answer>", D4, 1.0, 0.0)
case("tag_soup", "<<answer>>2<</answer>>", D4, 0.75, 0.0)
case("tag_with_attribute_is_text", "<think>x</think><answer id=1>2</answer>", D4, 0.0, 0.0)
case("comparison_signs_in_reasoning", "<think>2 < 4 and 10 > 4 </think><answer>1</answer>", D4, 1.0, 1.0)
case("empty_response", "", D4, 0.0, 0.0)
case("whitespace_only_response", " \n\t ", D4, 0.0, 0.0)
case("huge_response_1mb", fmt("1", think="a" * (1 << 20)), D4, 1.0, 1.0)
case("huge_response_no_tags", "left " * 40_000, D4, 0.0, 0.0)
case("binary_looking_reasoning", fmt("2", think="\x00\x01\x07\x1b[0m\ufffd\ufffd\x7f\u0085"), D4, 0.75, 1.0)
case("binary_looking_answer", fmt("\x00\ufffd\x01"), D4, 0.0, 1.0)
case("unicode_reasoning", fmt("1", think="客厅在左边 \U0001f6aa, 距离 2 米"), D4, 1.0, 1.0)
CUSTOM = {"think_tag": "reasoning", "answer_tag": "action"}
case("custom_tags", "<reasoning>x</reasoning><action>2</action>", D4, 0.75, 1.0, CUSTOM)
case("custom_tags_default_tags_are_text", fmt("1"), D4, 0.0, 0.0, CUSTOM)
case("format_weight_half", fmt("2"), D4, 0.75, 1.0, {"format_weight": 0.5})
case("format_weight_zero", "2", D4, 0.75, 0.0, {"format_weight": 0.0})

# ---- object_confirm. 10_000-pixel view: present >= 100, absent <= 5 (defaults 1 %, 0.05 %).
case("confirm_present_true_1", fmt("True"), conf(500), 1.0, 1.0)
case("confirm_present_false_0", fmt("False"), conf(500), 0.0, 1.0)
case("confirm_present_unconfirmed_half", fmt("Unconfirmed"), conf(500), 0.5, 1.0)
case("confirm_present_outdoor_0", fmt("Outdoor"), conf(500), 0.0, 1.0)
case("confirm_absent_false_1", fmt("False"), conf(0), 1.0, 1.0)
case("confirm_absent_true_0", fmt("True"), conf(0), 0.0, 1.0)
case("confirm_absent_outdoor_1", fmt("Outdoor"), conf(3), 1.0, 1.0)
case("confirm_absent_unconfirmed_half", fmt("Unconfirmed"), conf(0), 0.5, 1.0)
case("confirm_between_true_half", fmt("True"), conf(50), 0.5, 1.0)
case("confirm_between_false_half", fmt("False"), conf(50), 0.5, 1.0)
case("confirm_between_unconfirmed_half", fmt("Unconfirmed"), conf(50), 0.5, 1.0)
case("confirm_between_unreadable_0", fmt("maybe"), conf(50), 0.0, 1.0)
case("confirm_at_present_threshold_is_present", fmt("True"), conf(100), 1.0, 1.0)
case("confirm_just_below_present_is_between", fmt("True"), conf(99), 0.5, 1.0)
case("confirm_at_absent_threshold_is_absent", fmt("False"), conf(5), 1.0, 1.0)
case("confirm_just_above_absent_is_between", fmt("False"), conf(6), 0.5, 1.0)
case("confirm_yes_means_true", fmt("yes"), conf(500), 1.0, 1.0)
case("confirm_no_means_false", fmt("No."), conf(0), 1.0, 1.0)
case("confirm_lowercase_with_period", fmt("true."), conf(500), 1.0, 1.0)
case("confirm_filler_words", fmt("The answer is True"), conf(500), 1.0, 1.0)
case("confirm_number_is_unreadable", fmt("1"), conf(500), 0.0, 1.0)
case("confirm_two_words_unreadable", fmt("True False"), conf(500), 0.0, 1.0)
case("confirm_custom_thresholds_between", fmt("True"), conf(300, present_threshold=0.05, absent_threshold=0.01), 0.5, 1.0)
case("confirm_custom_thresholds_present", fmt("True"), conf(500, present_threshold=0.05, absent_threshold=0.01), 1.0, 1.0)
case("confirm_bare_answer", "True", conf(500), 1.0, 0.0)

# ---- floor_switch and stagnation_ban: 1 if the 1/0 answer matches.
case("floor_switch_1_when_should", fmt("1"), flag("floor_switch", True), 1.0, 1.0)
case("floor_switch_0_when_should", fmt("0"), flag("floor_switch", True), 0.0, 1.0)
case("floor_switch_0_when_should_not", fmt("0"), flag("floor_switch", False), 1.0, 1.0)
case("floor_switch_yes_means_1", fmt("Yes"), flag("floor_switch", True), 1.0, 1.0)
case("floor_switch_other_number_0", fmt("2"), flag("floor_switch", False), 0.0, 1.0)
case("floor_switch_unreadable_0", fmt("stay"), flag("floor_switch", False), 0.0, 1.0)
case("stagnation_ban_1_when_should", fmt("1"), flag("stagnation_ban", True), 1.0, 1.0)
case("stagnation_ban_1_when_should_not", fmt("1"), flag("stagnation_ban", False), 0.0, 1.0)
case("stagnation_ban_false_means_0", fmt("false"), flag("stagnation_ban", False), 1.0, 1.0)
case("stagnation_ban_negative_one_0", fmt("-1"), flag("stagnation_ban", True), 0.0, 1.0)

# ---- malformed targets: an error naming the field.
error("gt_not_json", '{"v":1,', "$")
error("gt_empty_string", "", "$")
error("gt_not_an_object", "[1, 2]", "$")
error("gt_nan_literal", '{"v":1,"task":"frontier_select","candidates":[1],"distances":[NaN]}', "$")
error("gt_number_out_of_range", '{"v":1,"task":"frontier_select","candidates":[1],"distances":[1e400]}', "$")
error("gt_nested_127_deep_is_read", json.dumps({"v": 1, "task": "floor_switch", "should_switch": True})[:-1]
      + ', "goal": ' + "[" * 126 + "]" * 126 + "}", "goal")
error("gt_nested_128_deep_is_refused", json.dumps({"v": 1, "task": "floor_switch", "should_switch": True})[:-1]
      + ', "goal": ' + "[" * 127 + "]" * 127 + "}", "$")
error("gt_lone_surrogate_escape", '{"v": 1, "task": "floor_switch", "should_switch": true, "goal": "\\ud800"}', "$")
case("surrogate_pair_escape_is_fine", fmt("1"), '{"v": 1, "task": "floor_switch", "should_switch": true, "goal": "\\ud83d\\udeaa"}', 1.0, 1.0)
error("gt_missing_version", json.dumps({"task": "floor_switch", "should_switch": True}), "v")
error("gt_newer_version", json.dumps({"v": 2, "task": "floor_switch", "should_switch": True}), "v")
error("gt_newer_version_checked_before_task", json.dumps({"v": 3, "task": "teleport", "where": 1}), "v")
error("gt_version_zero", json.dumps({"v": 0, "task": "floor_switch", "should_switch": True}), "v")
error("gt_version_string", json.dumps({"v": "1", "task": "floor_switch", "should_switch": True}), "v")
error("gt_missing_task", json.dumps({"v": 1, "should_switch": True}), "task")
error("gt_unknown_task", json.dumps({"v": 1, "task": "teleport"}), "task")
error("gt_unknown_field_typo", json.dumps({"v": 1, "task": "frontier_select", "candidates": [1], "distance": [1]}), "distance")
error("gt_empty_key", json.dumps({"v": 1, "task": "floor_switch", "should_switch": True, "": 1}), '""')
error("gt_field_of_another_task", json.dumps({"v": 1, "task": "floor_switch", "should_switch": True, "should_ban": False}), "should_ban")
error("gt_goal_not_a_string", sel([1], [1.0], goal=7), "goal")
error("gt_missing_candidates", json.dumps({"v": 1, "task": "frontier_select", "distances": [1.0]}), "candidates")
error("gt_empty_candidates", sel([], []), "candidates")
error("gt_candidate_zero", sel([0, 1], [1.0, 2.0]), "candidates[0]")
error("gt_candidate_not_integer", sel([1, 1.5], [1.0, 2.0]), "candidates[1]")
error("gt_duplicate_candidate", sel([1, 2, 1], [1.0, 2.0, 3.0]), "candidates[2]")
error("gt_negative_distance", sel([1, 2, 3], [1.0, 2.0, -1.0]), "distances[2]")
error("gt_distance_string", sel([1, 2], [1.0, "far"]), "distances[1]")
error("gt_distance_bool", sel([1, 2], [True, 2.0]), "distances[0]")
error("gt_distances_length_mismatch", sel([1, 2, 3], [1.0, 2.0]), "distances")
error("gt_missing_distances", json.dumps({"v": 1, "task": "stair_select", "candidates": [1]}), "distances")
error("gt_pixel_count_missing", json.dumps({"v": 1, "task": "object_confirm", "image_pixels": 100}), "pixel_count")
error("gt_pixel_count_negative", conf(-1), "pixel_count")
error("gt_pixel_count_exceeds_view", conf(20_000), "pixel_count")
error("gt_image_pixels_zero", conf(0, image_pixels=0), "image_pixels")
error("gt_thresholds_out_of_order", conf(10, present_threshold=0.001, absent_threshold=0.01), "absent_threshold")
error("gt_present_threshold_above_1", conf(10, present_threshold=1.5), "present_threshold")
error("gt_should_switch_string", json.dumps({"v": 1, "task": "floor_switch", "should_switch": "yes"}), "should_switch")
error("gt_missing_should_ban", json.dumps({"v": 1, "task": "stagnation_ban"}), "should_ban")

# ---- stair_type: 1 for the right word (up, down, none), anything else 0.
# (After the error cases, so the rows above stay where they were.)
def stair(way, **extra):
    return json.dumps({"v": 1, "task": "stair_type", "stair": way, **extra})


for truth in ("up", "down", "none"):
    for said in ("up", "down", "none"):
        case(f"stair_type_{said}_when_{truth}", fmt(said), stair(truth), 1.0 if said == truth else 0.0, 1.0)
case("stair_type_filler_and_case", fmt("Stair: Down."), stair("down"), 1.0, 1.0)
case("stair_type_bare_word_format_0", "none", stair("none"), 1.0, 0.0)
case("stair_type_yes_is_no_answer", fmt("yes"), stair("up"), 0.0, 1.0)
case("stair_type_number_is_no_answer", fmt("1"), stair("up"), 0.0, 1.0)
case("stair_type_two_words_unreadable", fmt("up or down"), stair("up"), 0.0, 1.0)
case("stair_type_longer_word_unreadable", fmt("upstairs"), stair("up"), 0.0, 1.0)
case("stair_type_garbage_scores_0", "\x00\ufffd<answer>down", stair("none"), 0.0, 0.0)
case("stair_type_last_answer_block_counts", "<think>x</think><answer>up</answer><answer>down</answer>",
     stair("down", goal="bed"), 1.0, 0.0)
case("stair_word_is_no_answer_to_floor_switch", fmt("up"), flag("floor_switch", True), 0.0, 1.0)
case("stair_word_is_no_answer_to_confirm", fmt("none"), conf(0), 0.0, 1.0)
case("stair_word_is_no_marker", fmt("down"), D4, 0.0, 1.0)
error("gt_missing_stair", json.dumps({"v": 1, "task": "stair_type"}), "stair")
error("gt_stair_not_a_word", stair("sideways"), "stair")
error("gt_stair_capitalised", stair("Up"), "stair")
error("gt_stair_bool", json.dumps({"v": 1, "task": "stair_type", "stair": True}), "stair")
error("gt_field_of_another_task_on_stair_type", stair("up", should_ban=True), "should_ban")

names = [c["name"] for c in cases]
assert len(names) == len(set(names)), "duplicate case names"
with OUT.open("w", encoding="utf-8") as f:
    for c in cases:
        f.write(json.dumps(c) + "\n")  # ASCII-only, so no reader splits a line at U+2028 or NEL
print(f"wrote {len(cases)} cases to {OUT}")
