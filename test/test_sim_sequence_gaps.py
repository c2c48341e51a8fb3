"""The count of messages a subscription skipped, by publication sequence numbers (ROS-free)."""
from flexbeam_sim.sim.sequence_gaps import SequenceGaps
from flexbeam_sim.sim.sequence_gaps import UNSUPPORTED


def take_all(gaps, numbers):
    return [gaps.taken(n) for n in numbers]


def test_gaps_of_one_publisher_are_counted():
    gaps = SequenceGaps()
    gaps.publishers(1)
    assert take_all(gaps, [1, 2, 5, 6, 10]) == [0, 0, 2, 0, 3]
    assert gaps.missed == 5


def test_the_first_number_is_the_baseline_not_a_loss():
    gaps = SequenceGaps()
    gaps.publishers(1)
    assert gaps.taken(400) == 0      # a publisher that published before we matched
    assert gaps.taken(403) == 2
    assert gaps.missed == 2


def test_a_message_before_its_matched_event_counts_as_the_one_publisher():
    gaps = SequenceGaps()
    assert gaps.taken(1) == 0        # its matched event not heard yet
    gaps.publishers(1)               # that publisher's event: the baseline stays
    assert gaps.taken(4) == 2
    assert gaps.missed == 2


def test_accepted_plus_missed_equals_sent_for_any_subset_taken():
    sent = range(1, 3001)
    taken = [n for n in sent if n % 7 and n % 11 or n in (1, 3000)]
    gaps = SequenceGaps()
    gaps.publishers(1)
    take_all(gaps, taken)
    assert len(taken) + gaps.missed == len(sent)


def test_nothing_is_counted_while_two_publishers_are_matched():
    gaps = SequenceGaps()
    gaps.publishers(1)
    take_all(gaps, [1, 2, 3])
    gaps.publishers(2)
    assert take_all(gaps, [900, 4, 950, 7]) == [0, 0, 0, 0]
    assert gaps.missed == 0


def test_a_change_of_publishers_starts_a_new_baseline():
    gaps = SequenceGaps()
    gaps.publishers(1)
    take_all(gaps, [1, 2, 3])
    gaps.publishers(2)
    gaps.publishers(1)               # one left: which one is not known
    assert gaps.taken(500) == 0
    assert gaps.taken(502) == 1
    gaps.publishers(0)               # it left too, and a new one comes
    gaps.publishers(1)
    assert gaps.taken(9000) == 0
    assert gaps.missed == 1


def test_a_number_going_back_starts_a_new_baseline():
    gaps = SequenceGaps()
    gaps.publishers(1)
    take_all(gaps, [10, 11, 12])
    before = gaps.baselines
    assert gaps.taken(1) == 0        # a restarted publisher, events coalesced
    assert gaps.taken(3) == 1
    assert gaps.taken(3) == 0        # a repeated number is not forward either
    assert gaps.baselines == before + 2
    assert gaps.missed == 1


def test_a_middleware_without_numbers_counts_nothing_and_says_so():
    gaps = SequenceGaps()
    gaps.publishers(1)
    assert take_all(gaps, [UNSUPPORTED] * 3) == [0, 0, 0]
    assert not gaps.supported and gaps.missed == 0
