// Instructions and estimated cycles per call of a function on a Cortex-M4F,
// from QEMU's execution trace, for tools/target_cost.sh.
//
//   trace_cost DISASSEMBLY TRACE ENTRY RETURN...
//
// DISASSEMBLY is `arm-none-eabi-objdump -d` of the program, TRACE QEMU's
// `-singlestep -d exec,nochain` log (one line per executed instruction), ENTRY
// the function's address, RETURN the addresses calls to it return to (hex).
// A call is every instruction from ENTRY up to, not including, the next
// RETURN. Prints one line: calls, then per call (the mean over the calls):
// instructions, estimated cycles, VDIV, VSQRT, multiply-accumulates, loads and
// stores (words and floats, by instruction), taken branches; then the bytes of
// the functions the calls ran (their whole code, from the disassembly's
// labels), the cycles of the floating-point arithmetic alone (VADD ... VDIV,
// VSQRT, VCVT, VCMP: what the call costs if every load, store, move and branch
// were free); then the worst case: the most estimated cycles of one call, that
// call's number (from 0) and its instructions. With TRACE_COST_CALLS=FILE,
// also writes each call's instructions and estimated cycles to FILE, a line each.
// With TRACE_COST_MNEMONICS set, also writes to standard error, per call, each
// mnemonic's count and estimated cycles, most cycles first: where a law's time goes.
// With TRACE_COST_CALL=N, call N's instructions and each one's estimated cycles.
//
// The cycle model (Cortex-M4 Technical Reference Manual, r0p1, ch. 3 and the
// FPU's ch. 7; no wait states, no interrupts): 1 per instruction, except
//   LDR/STR/VLDR/VSTR (any width)       2, or 1 right after another load or store (pipelined)
//   LDRD/STRD                           3
//   LDM/STM/PUSH/POP, VLDM/VSTM/VPUSH/VPOP  1 + registers (a D register counts 2)
//   VMLA/VMLS/VNMLA/VNMLS/VFMA/VFMS/VFNMA/VFNMS  3
//   VDIV, VSQRT                         14
//   MLA/MLS, SMLAL, UMLAL               2
//   SDIV/UDIV                           7 (2 to 12, by the operands)
//   a taken branch (B, BL, BX, BLX, CBZ/CBNZ, a POP or LDR into pc)  + 2 (pipeline refill)
// It is an estimate: it ignores register dependencies between FPU
// instructions (a result used by the next one can stall a cycle) and bus
// contention; the instruction counts are exact.
#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Instruction {
    std::string mnemonic, operands;
    unsigned size = 2;
};

std::string base_of(const std::string& mnemonic) {
    // vmul.f32 -> vmul, ldr.w -> ldr
    const auto dot = mnemonic.find('.');
    return dot == std::string::npos ? mnemonic : mnemonic.substr(0, dot);
}

bool starts(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

// Registers in a list {r4, r5, lr} or {s16-s23} / {d8-d9}.
unsigned register_count(const std::string& operands) {
    const auto open = operands.find('{'), close = operands.find('}');
    if (open == std::string::npos || close == std::string::npos) return 1;
    const std::string list = operands.substr(open + 1, close - open - 1);
    unsigned count = 0;
    std::stringstream items(list);
    std::string item;
    while (std::getline(items, item, ',')) {
        while (!item.empty() && item.front() == ' ') item.erase(item.begin());
        const auto dash = item.find('-');
        unsigned n = 1;
        if (dash != std::string::npos) n = static_cast<unsigned>(std::stoi(item.substr(dash + 2)) - std::stoi(item.substr(1, dash - 1)) + 1);
        count += item[0] == 'd' ? 2 * n : n;
    }
    return count;
}

struct Totals {
    double instructions = 0, cycles = 0, vdiv = 0, vsqrt = 0, mac = 0, memory = 0, taken = 0;
    double arithmetic = 0;  // cycles of floating-point arithmetic (VADD ... VSQRT, VCVT): the floor without moves
};

// The disassembly: each instruction by address, and where each function starts.
void read_program(const char* path, std::map<std::uint32_t, Instruction>& program, std::map<std::uint32_t, std::string>& functions) {
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
        // "00000478 <name>:" starts a function.
        if (line.size() > 10 && line[8] == ' ' && line[9] == '<' && line.back() == ':') {
            functions[static_cast<std::uint32_t>(std::stoul(line.substr(0, 8), nullptr, 16))] = line.substr(10, line.size() - 12);
            continue;
        }
        // "     478:\tb580      \tpush\t{r7, lr}"
        const auto colon = line.find(":\t");
        if (colon == std::string::npos) continue;
        std::uint32_t address = 0;
        try {
            address = static_cast<std::uint32_t>(std::stoul(line.substr(0, colon), nullptr, 16));
        } catch (...) {
            continue;
        }
        std::stringstream fields(line.substr(colon + 2));
        std::string bytes, mnemonic, operands;
        if (!std::getline(fields, bytes, '\t') || !std::getline(fields, mnemonic, '\t')) continue;
        std::getline(fields, operands);
        Instruction ins;
        ins.mnemonic = mnemonic;
        ins.operands = operands;
        std::stringstream words(bytes);
        std::string word;
        unsigned size = 0;
        while (words >> word) size += static_cast<unsigned>(word.size() / 2);
        ins.size = size ? size : 2;
        program[address] = ins;
    }
}

// The program counters of QEMU's trace, in the order they ran.
std::vector<std::uint32_t> read_trace(const char* path) {
    std::vector<std::uint32_t> pcs;
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
        // "Trace 0: 0x7f... [00800408/0000007c/00000110/ff000201] name"
        const auto open = line.find('['), slash = line.find('/', line.find('[') + 1);
        if (open == std::string::npos || slash == std::string::npos) continue;
        const auto end = line.find('/', slash + 1);
        pcs.push_back(static_cast<std::uint32_t>(std::stoul(line.substr(slash + 1, end - slash - 1), nullptr, 16)));
    }
    return pcs;
}

// The estimated cycles of one executed instruction (mnemonic m) by the model above; `memory`
// says whether it loads or stores, and the counts of its kind are added to total.
double cycles_of(const Instruction& ins, const std::string& m, bool previous_memory, bool next_is_sequential, bool& memory,
                 Totals& total) {
    double cycles = 1;
    memory = false;
    if (m == "ldrd" || m == "strd") {
        cycles = 3, memory = true;
    } else if (starts(m, "ldm") || starts(m, "stm") || m == "push" || m == "pop" || starts(m, "vldm") || starts(m, "vstm") ||
               m == "vpush" || m == "vpop") {
        cycles = 1 + register_count(ins.operands), memory = true;
    } else if (starts(m, "ldr") || starts(m, "str") || m == "vldr" || m == "vstr") {
        cycles = previous_memory ? 1 : 2, memory = true;
    } else if (m == "vmla" || m == "vmls" || m == "vnmla" || m == "vnmls" || m == "vfma" || m == "vfms" || m == "vfnma" || m == "vfnms") {
        cycles = 3, total.mac += 1;
    } else if (m == "vdiv") {
        cycles = 14, total.vdiv += 1;
    } else if (m == "vsqrt") {
        cycles = 14, total.vsqrt += 1;
    } else if (m == "mla" || m == "mls" || m == "smlal" || m == "umlal") {
        cycles = 2;
    } else if (m == "sdiv" || m == "udiv") {
        cycles = 7;
    }
    static const std::set<std::string> fp_arithmetic = {"vadd", "vsub", "vmul", "vnmul", "vneg", "vabs", "vdiv", "vsqrt",
                                                        "vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma", "vfnms",
                                                        "vcvt", "vcmp", "vcmpe"};
    if (fp_arithmetic.count(m)) total.arithmetic += cycles;
    const bool branch = starts(m, "b") && m != "bic" && m != "bfi" && m != "bfc" && m != "bkpt";
    const bool writes_pc = ((m == "pop" || starts(m, "ldm")) && ins.operands.find("pc") != std::string::npos) ||
                           (starts(m, "ldr") && starts(ins.operands, "pc"));
    if ((branch || m == "cbz" || m == "cbnz" || writes_pc) && !next_is_sequential) cycles += 2, total.taken += 1;
    return cycles;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 5) {
        std::cerr << "usage: trace_cost DISASSEMBLY TRACE ENTRY RETURN...\n";
        return 2;
    }
    std::map<std::uint32_t, Instruction> program;
    std::map<std::uint32_t, std::string> functions;  // start address -> name
    read_program(argv[1], program, functions);
    const std::uint32_t entry = static_cast<std::uint32_t>(std::stoul(argv[3], nullptr, 16));
    std::set<std::uint32_t> returns;
    for (int i = 4; i < argc; ++i) returns.insert(static_cast<std::uint32_t>(std::stoul(argv[i], nullptr, 16)));

    const std::vector<std::uint32_t> pcs = read_trace(argv[2]);

    Totals total;
    std::map<std::string, std::pair<double, double>> by_mnemonic;  // count, cycles
    long calls = 0;
    std::vector<std::pair<double, double>> per_call;  // instructions, cycles of each call
    std::set<std::uint32_t> ran;  // functions, by start address
    bool inside = false, previous_memory = false;
    // TRACE_COST_CALL=N: call N's instructions (from 0), each with its estimated cycles, to standard error.
    const long watched = std::getenv("TRACE_COST_CALL") ? std::atol(std::getenv("TRACE_COST_CALL")) : -1;
    for (size_t k = 0; k < pcs.size(); ++k) {
        const std::uint32_t pc = pcs[k];
        if (!inside) {
            if (pc != entry) continue;
            inside = true;
            previous_memory = false;
            ++calls;
            per_call.emplace_back(0, 0);
        } else if (returns.count(pc)) {
            inside = false;
            continue;
        }
        const auto found = program.find(pc);
        if (found == program.end()) {
            std::cerr << "trace_cost: no instruction at " << std::hex << pc << " in the disassembly\n";
            return 1;
        }
        const Instruction& ins = found->second;
        if (auto f = functions.upper_bound(pc); f != functions.begin()) ran.insert(std::prev(f)->first);
        const std::string m = base_of(ins.mnemonic);
        const bool next_is_sequential = k + 1 < pcs.size() && pcs[k + 1] == pc + ins.size;
        bool memory = false;
        const double cycles = cycles_of(ins, m, previous_memory, next_is_sequential, memory, total);
        total.memory += memory ? 1 : 0;
        previous_memory = memory;
        total.instructions += 1;
        total.cycles += cycles;
        per_call.back().first += 1;
        per_call.back().second += cycles;
        if (watched == calls - 1) std::fprintf(stderr, "%8x %-8s %-40s %5.1f\n", pc, ins.mnemonic.c_str(), ins.operands.c_str(), cycles);
        by_mnemonic[m].first += 1;
        by_mnemonic[m].second += cycles;
    }
    if (calls == 0) {
        std::cerr << "trace_cost: the function at " << argv[3] << " never ran\n";
        return 1;
    }
    // A function's size: up to the next function, or past its last instruction.
    std::uint32_t bytes = 0;
    for (std::uint32_t start : ran) {
        auto next = functions.upper_bound(start);
        const std::uint32_t end = next != functions.end() ? next->first : std::prev(program.end())->first + std::prev(program.end())->second.size;
        bytes += end - start;
    }
    if (std::getenv("TRACE_COST_MNEMONICS")) {
        std::vector<std::pair<std::string, std::pair<double, double>>> rows(by_mnemonic.begin(), by_mnemonic.end());
        std::stable_sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.second.second > b.second.second; });
        for (const auto& [mnemonic, row] : rows)
            std::fprintf(stderr, "%-8s %8.2f instructions %8.2f cycles\n", mnemonic.c_str(), row.first / calls, row.second / calls);
    }
    size_t worst = 0;  // the first of the calls that cost most
    for (size_t i = 1; i < per_call.size(); ++i)
        if (per_call[i].second > per_call[worst].second) worst = i;
    if (const char* file = std::getenv("TRACE_COST_CALLS")) {
        std::ofstream out(file);
        for (const auto& [instructions, cycles] : per_call) out << instructions << " " << cycles << "\n";
    }
    std::printf("%ld %.2f %.2f %.2f %.2f %.2f %.2f %.2f %u %.2f %.0f %zu %.0f\n", calls, total.instructions / calls, total.cycles / calls,
                total.vdiv / calls, total.vsqrt / calls, total.mac / calls, total.memory / calls, total.taken / calls, bytes,
                total.arithmetic / calls, per_call[worst].second, worst, per_call[worst].first);
    return 0;
}
