import torch

# small networks: one thread is fastest and avoids oversubscribing a 2-core machine
torch.set_num_threads(1)
