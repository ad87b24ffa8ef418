"""Networks of macmarl: stacked per-agent layers, actors, critics, attention, PopArt."""

from macmarl.networks.actor import StackedActor, mixed_log_probs
from macmarl.networks.critic import AgentCentricCritic, encoder_selection
from macmarl.networks.popart import PopArt
from macmarl.networks.time_embedding import SinusoidalTimeEmbedding

__all__ = ["AgentCentricCritic", "PopArt", "SinusoidalTimeEmbedding", "StackedActor", "encoder_selection",
           "mixed_log_probs"]
