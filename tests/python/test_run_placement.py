"""Where `tools/hexapod run` puts a lock-step run's processes: the pure parts
(the /proc/interrupts reader and the choice of CPUs)."""
from hexapod_tools import run

PROC_INTERRUPTS = """\
           CPU0       CPU1       CPU2
  0:         16          0          0   IO-APIC   2-edge      timer
 36:          3     772793         10   PCI-MSIX-0000:00:02.0   1-edge      virtio1-req.0
 38:        100      23255          5   PCI-MSIX-0000:00:03.0   1-edge      virtio2-input.0
NMI:          9          9          9   Non-maskable interrupts
LOC:    5000000    4000000    3000000   Local timer interrupts
ERR:          0
"""


def test_device_interrupts_count_the_numbered_lines_per_cpu_only():
    assert run.device_interrupts_per_cpu(PROC_INTERRUPTS) == {0: 119, 1: 796048, 2: 15}
    assert run.device_interrupts_per_cpu("") == {}


def test_the_simulator_and_the_controller_get_the_quietest_cpu_and_the_logger_the_next():
    irqs = run.device_interrupts_per_cpu(PROC_INTERRUPTS)
    assert run.lockstep_cpus({0, 1, 2}, irqs) == (2, 0)
    assert run.lockstep_cpus({1, 2}, irqs) == (2, 1)
    assert run.lockstep_cpus({0, 1}, {}) == (0, 1)


def test_one_cpu_is_not_split():
    assert run.lockstep_cpus({3}, {3: 5}) is None
    assert run.pin_prefix(None) == []
